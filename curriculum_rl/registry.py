"""Task plugins and their discovery through the ``curriculum_rl.tasks`` entry-point group.

A task package exposes one :class:`TaskPlugin` object and registers it in its
``pyproject.toml``::

    [project.entry-points."curriculum_rl.tasks"]
    my_task = "my_package.plugin:PLUGIN"

:func:`list_tasks` reads the entry-point names without importing anything; :func:`load_task`
imports exactly one plugin and fails loudly, naming the entry point, if it is broken;
:func:`load_installed` loads them all.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from curriculum_rl.envs.batched import BatchedEnv

ENTRY_POINT_GROUP = "curriculum_rl.tasks"


class TaskNotFoundError(LookupError):
    """Raised for a task name no installed plugin provides."""


class BrokenPluginError(ImportError):
    """Raised when an entry point cannot be loaded or does not hold a :class:`TaskPlugin`."""


@dataclass(frozen=True)
class MetricSpec:
    """A per-episode metric a task reports.

    Attributes:
        name: key in ``StepResult.episode`` and, prefixed, in the logs (``eval/<name>``).
        description: one line for the README and ``--list-tasks``.
        higher_is_better: direction used by plateau criteria and plots.
    """

    name: str
    description: str
    higher_is_better: bool = True


def is_plain_data(value: Any) -> bool:
    """Whether ``value`` is what a config holds as it is: ``None``, a bool, int, float or str,
    or lists, tuples and str-keyed mappings of those."""
    if value is None or isinstance(value, bool | int | float | str):
        return True
    if isinstance(value, list | tuple):
        return all(is_plain_data(v) for v in value)
    if isinstance(value, Mapping):
        return all(isinstance(k, str) and is_plain_data(v) for k, v in value.items())
    return False


# A stage generator turns a few keyword parameters into the ordered stage list.
StageGenerator = Callable[..., Sequence[Any]]


@dataclass(frozen=True)
class TaskPlugin:
    """Everything the core needs to know about a task.

    Attributes:
        name: snake_case task name used on the command line (``task=<name>``).
        description: one line shown by ``curriculum-rl --list-tasks``.
        params_type: dataclass of the knobs curricula turn (one instance per stage).
        env_config_type: dataclass of the run-wide env options (observation variant, ...).
        env_type: the env class, called as ``env_type(num_envs, params, env_config, seed)``
            (any callable with that signature that pickles by reference: env worker processes
            receive it); :meth:`make_env` builds an env with it.
        metrics: the metrics the env reports per episode.
        primary_metric: the success metric (e.g. ``solved_fraction``) curricula promote on.
        curricula: curriculum name -> stage generator ``(**kwargs) -> list[Stage]``.
        default_curriculum: the curriculum used for ``curriculum=default``.
        variants: named params presets to evaluate on (e.g. Baoding's ``P1``, ``P2``).
        condition_names: names of the values of the episode statistic ``condition`` (e.g.
            ``("hold", "cw", "ccw")``); evaluation then also reports each metric per condition.
        render: optional ``render(env, index) -> RGB array`` for videos.
        recording_presets: named rollout recordings for ``curriculum-rl-analyze record --preset``:
            each a sequence of ``(variant, episodes)`` pairs recorded into one dataset (e.g.
            ``{"sv": (("SV_cw", 500), ("SV_ccw", 500))}``); see ``curriculum_rl.analysis.presets``.
        run_config: the task's run settings, nested like the run config (``task.env``
            defaults, ``algo``, ``collector``, ``eval``, ``checkpoint``, ``total_frames``, ...),
            composed over the core's defaults when the task is chosen (``task=<name>``); plain
            data only. ``task.name`` is the plugin's ``name``, not given here.
        env_config_default: the ``task.env`` defaults as an ``env_config_type`` instance, where
            they differ from the type's own (one env config type serving several tasks).
        default_params: ``default_params(env_config) -> params``, the first stage's base, for
            tasks whose params fields depend on the env config (the gymnasium tasks' knobs);
            ``None``: ``params_type()``. Stage generators with a ``base_params`` parameter get it.
    """

    name: str
    description: str
    params_type: type
    env_config_type: type
    env_type: Callable[..., BatchedEnv]
    metrics: tuple[MetricSpec, ...]
    primary_metric: str
    curricula: Mapping[str, StageGenerator]
    default_curriculum: str
    variants: Mapping[str, Any] = field(default_factory=dict)
    condition_names: tuple[str, ...] = ()
    render: Callable[..., Any] | None = None
    run_config: Mapping[str, Any] = field(default_factory=dict)
    recording_presets: Mapping[str, Sequence[tuple[str, int]]] = field(default_factory=dict)
    env_config_default: Any = None
    default_params: Callable[[Any], Any] | None = None

    def __post_init__(self) -> None:
        if not dataclasses.is_dataclass(self.params_type):
            raise TypeError(f"task {self.name!r}: params_type must be a dataclass")
        if not dataclasses.is_dataclass(self.env_config_type):
            raise TypeError(f"task {self.name!r}: env_config_type must be a dataclass")
        if self.env_config_default is not None and not isinstance(
            self.env_config_default, self.env_config_type
        ):
            raise TypeError(
                f"task {self.name!r}: env_config_default must be a {self.env_config_type.__name__}"
            )
        names = {m.name for m in self.metrics}
        if self.primary_metric not in names:
            raise ValueError(
                f"task {self.name!r}: primary_metric {self.primary_metric!r} is not one of "
                f"its metrics {sorted(names)}"
            )
        if self.default_curriculum not in self.curricula:
            raise ValueError(
                f"task {self.name!r}: default_curriculum {self.default_curriculum!r} is not one "
                f"of its curricula {sorted(self.curricula)}"
            )
        if not isinstance(self.run_config, Mapping) or not is_plain_data(self.run_config):
            raise TypeError(
                f"task {self.name!r}: run_config must be a mapping of plain data (str keys; "
                "None, bool, int, float, str, lists and mappings of them)"
            )
        task = self.run_config.get("task")
        if isinstance(task, Mapping) and "name" in task:
            raise ValueError(
                f"task {self.name!r}: run_config sets task.name; it is the plugin's name"
            )

    def make_env(self, num_envs: int, params: Any, env_config: Any, seed: int) -> BatchedEnv:
        """``num_envs`` envs of the task with ``params`` and ``env_config``, seeded with
        ``seed``."""
        return self.env_type(num_envs, params, env_config, seed)

    def default_env_config(self) -> Any:
        """The ``task.env`` defaults (an ``env_config_type`` instance)."""
        if self.env_config_default is not None:
            return self.env_config_default
        return self.env_config_type()

    def base_params(self, env_config: Any = None) -> Any:
        """The params stage changes apply to, for ``env_config`` (default: the defaults)."""
        if self.default_params is None:
            return self.params_type()
        return self.default_params(
            env_config if env_config is not None else self.default_env_config()
        )

    @property
    def curriculum_names(self) -> list[str]:
        """The curricula this task offers, ``default`` first."""
        return ["default", *sorted(self.curricula)]


def _entry_points() -> dict[str, EntryPoint]:
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        # The same distribution can be visible twice (e.g. editable + site-packages); first wins.
        found.setdefault(ep.name, ep)
    return found


def list_tasks() -> list[str]:
    """Names of the installed tasks, read from entry-point metadata without importing them."""
    return sorted(_entry_points())


def load_task(name: str) -> TaskPlugin:
    """Import and return the plugin registered as ``name``.

    Raises:
        TaskNotFoundError: no installed plugin has that name (the message lists those that do).
        BrokenPluginError: the entry point fails to import or holds something else.
    """
    eps = _entry_points()
    if name not in eps:
        available = ", ".join(sorted(eps)) or "(none installed)"
        raise TaskNotFoundError(f"unknown task {name!r}; installed tasks: {available}")
    return _load(name, eps[name])


def load_installed() -> dict[str, TaskPlugin | BrokenPluginError]:
    """Every installed task by name: its plugin, or the error that loading it raised."""
    out: dict[str, TaskPlugin | BrokenPluginError] = {}
    for name, ep in sorted(_entry_points().items()):
        try:
            out[name] = _load(name, ep)
        except BrokenPluginError as exc:
            out[name] = exc
    return out


def _load(name: str, ep: EntryPoint) -> TaskPlugin:
    try:
        plugin = ep.load()
    except Exception as exc:  # any import-time failure of third-party code
        raise BrokenPluginError(
            f"task plugin {name!r} (entry point '{ep.value}' in group '{ENTRY_POINT_GROUP}') "
            f"failed to load: {type(exc).__name__}: {exc}"
        ) from exc
    if not isinstance(plugin, TaskPlugin):
        raise BrokenPluginError(
            f"task plugin {name!r} (entry point '{ep.value}') is a {type(plugin).__name__}, "
            "not a curriculum_rl.TaskPlugin"
        )
    if plugin.name != name:
        raise BrokenPluginError(
            f"entry point {name!r} ('{ep.value}') holds the plugin of task {plugin.name!r}"
        )
    return plugin
