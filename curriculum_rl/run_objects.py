"""Config → run objects: a task's env config, stages, curriculum, variants and env factory.

Everything here is validated before any work starts, with messages that name the offending key
and the valid choices.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.curriculum.curriculum import Curriculum
from curriculum_rl.curriculum.generators import PromotionDefaults, stages_from_entries
from curriculum_rl.curriculum.stage import Stage
from curriculum_rl.envs.batched import BatchedEnv
from curriculum_rl.registry import TaskPlugin, is_plain_data


def to_container(node: Any) -> Any:
    """Plain Python data from an OmegaConf node (or pass plain data through)."""
    if isinstance(node, DictConfig) or OmegaConf.is_config(node):
        return OmegaConf.to_container(node, resolve=True)
    return node


def resolve_env_config(plugin: TaskPlugin, overrides: Mapping[str, Any] | None) -> Any:
    """The task's env config dataclass with ``overrides`` (``task.env.*``) applied and checked."""
    base = OmegaConf.structured(plugin.default_env_config())
    try:
        merged = OmegaConf.merge(base, to_container(overrides) or {})
    except Exception as exc:  # omegaconf raises several types for bad keys/values
        fields = [f.name for f in dataclasses.fields(plugin.env_config_type)]
        raise ConfigError(
            f"bad task.env override for task {plugin.name!r}: {exc}\ntask.env keys: {fields}"
        ) from exc
    try:
        return OmegaConf.to_object(merged)
    except ValueError as exc:  # the env config's own checks (__post_init__)
        raise ConfigError(f"task {plugin.name!r}: {exc}") from exc


def curriculum_name(plugin: TaskPlugin, name: str) -> str:
    """Resolve ``default`` and check the curriculum exists for the task."""
    resolved = plugin.default_curriculum if name == "default" else name
    if resolved not in plugin.curricula:
        raise ConfigError(
            f"task {plugin.name!r} has no curriculum {name!r}; "
            f"curriculum choices: {', '.join(plugin.curriculum_names)}"
        )
    return resolved


def build_stages(plugin: TaskPlugin, curriculum_cfg: Any, env_config: Any = None) -> list[Stage]:
    """The stage list from ``curriculum.stages`` (explicit) or the named generator.

    ``env_config`` (the run's resolved ``task.env``; default: the task's defaults) matters to
    tasks whose params depend on it (:attr:`TaskPlugin.default_params`).
    """
    cfg = to_container(curriculum_cfg) or {}
    params = dict(cfg.get("params") or {})
    params_for = dict(cfg.get("params_for") or {})
    base = plugin.base_params(env_config)
    if cfg.get("stages"):
        if params_for:
            raise ConfigError(
                "curriculum.params_for sets a generator's parameters; curriculum.stages lists "
                "the stages explicitly instead: give one or the other"
            )
        try:
            promotion = params.pop("promotion", {})
            defaults = PromotionDefaults(**{"metric": f"eval/{plugin.primary_metric}", **promotion})
            return stages_from_entries(cfg["stages"], base, defaults)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"curriculum.stages of task {plugin.name!r}: {exc}") from exc
    name = curriculum_name(plugin, cfg.get("name", "default"))
    for other, extra in params_for.items():
        _check_params_for(plugin, other, extra)
    params.update(params_for.get(name) or {})
    generator = plugin.curricula[name]
    takes_base = "base_params" in inspect.signature(generator).parameters
    if takes_base and "base_params" in params:
        raise ConfigError(
            f"curriculum {name!r} of task {plugin.name!r}: base_params comes from the task's "
            "env config, not from curriculum.params"
        )
    _refuse_unknown_params(plugin, name, params, "curriculum.params")
    if takes_base:
        params["base_params"] = base
    missing = [p for p in required_params(generator) if p not in params]
    if missing:
        raise ConfigError(
            f"curriculum {name!r} of task {plugin.name!r} needs curriculum.params."
            f"{', curriculum.params.'.join(missing)}"
        )
    try:
        stages = list(generator(**params))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"curriculum {name!r} of task {plugin.name!r}: {exc}") from exc
    if not stages:
        raise ConfigError(f"curriculum {name!r} of task {plugin.name!r} produced no stages")
    return stages


def _check_params_for(plugin: TaskPlugin, name: str, params: Any) -> None:
    """``curriculum.params_for.<name>`` names a curriculum of the task and only parameters its
    generator takes, whether or not that curriculum is the one running (a sweep runs them all)."""
    if name not in plugin.curricula:
        raise ConfigError(
            f"curriculum.params_for.{name}: task {plugin.name!r} has no curriculum {name!r}; "
            f"curriculum choices: {', '.join(plugin.curriculum_names)}"
        )
    if not isinstance(params, dict):
        raise ConfigError(
            f"curriculum.params_for.{name} must map parameter names to values, got {params!r}"
        )
    _refuse_unknown_params(plugin, name, params, f"curriculum.params_for.{name}")


def _refuse_unknown_params(
    plugin: TaskPlugin, name: str, params: dict[str, Any], where: str
) -> None:
    """Refuse keys of ``params`` (set at ``where``) that curriculum ``name``'s generator does not
    take; ``base_params`` is the core's, never a config's."""
    accepted = inspect.signature(plugin.curricula[name]).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in accepted.values()):
        return
    unknown = sorted((set(params) - set(accepted)) | ({"base_params"} & set(params)))
    if unknown:
        raise ConfigError(
            f"curriculum {name!r} of task {plugin.name!r} has no parameter(s) {unknown} "
            f"({where}); it accepts: {sorted(set(accepted) - {'base_params'})}"
        )


def required_params(generator: Any) -> list[str]:
    """The parameters a stage generator has no default for (``base_params`` is the core's)."""
    return [
        p.name
        for p in inspect.signature(generator).parameters.values()
        if p.default is inspect.Parameter.empty
        and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        and p.name != "base_params"
    ]


def generator_defaults(generator: Any) -> dict[str, Any]:
    """The defaults of a stage generator's parameters that a config can hold (plain data; tuples
    become lists), by name: the ``curriculum.params`` a run of that curriculum composes with.
    ``base_params`` (the core's) and defaults of other kinds (left to the signature) are not
    among them."""
    return {
        p.name: config_value(p.default)
        for p in inspect.signature(generator).parameters.values()
        if p.default is not inspect.Parameter.empty
        and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        and p.name != "base_params"
        and is_plain_data(p.default)
    }


def config_value(value: Any) -> Any:
    """Plain data (:func:`~curriculum_rl.registry.is_plain_data`) as a config holds it: tuples
    as lists, mappings as dicts."""
    if isinstance(value, list | tuple):
        return [config_value(v) for v in value]
    if isinstance(value, Mapping):
        return {k: config_value(v) for k, v in value.items()}
    return value


def build_curriculum(plugin: TaskPlugin, curriculum_cfg: Any, env_config: Any = None) -> Curriculum:
    """The curriculum object of a run (``env_config``: see :func:`build_stages`)."""
    cfg = to_container(curriculum_cfg) or {}
    after_last = cfg.get("after_last", "continue")
    if after_last not in ("continue", "stop"):
        raise ConfigError(f"curriculum.after_last={after_last!r}; choices: continue, stop")
    stages = build_stages(plugin, cfg, env_config)
    try:
        return Curriculum(stages, after_last=after_last)
    except ValueError as exc:
        raise ConfigError(f"curriculum of task {plugin.name!r}: {exc}") from exc


def resolve_variant(plugin: TaskPlugin, curriculum: Curriculum, on: str) -> tuple[str, Any]:
    """Params to evaluate on: a task variant, a stage name/index, ``current`` or ``last``."""
    if on in plugin.variants:
        return on, plugin.variants[on]
    if on == "current":
        return curriculum.stage.name, curriculum.stage.params
    if on == "last":
        return curriculum.stages[-1].name, curriculum.stages[-1].params
    names = [s.name for s in curriculum.stages]
    if on in names:
        return on, curriculum.stages[names.index(on)].params
    if on.isdigit() and int(on) < len(names):
        return names[int(on)], curriculum.stages[int(on)].params
    raise ConfigError(
        f"evaluate.on={on!r} is not a variant of task {plugin.name!r} "
        f"({', '.join(plugin.variants) or 'none'}), a stage name, an index, 'current' or 'last'"
    )


@dataclass(frozen=True)
class EnvFactory:
    """Picklable ``(num_envs, seed) -> BatchedEnv`` for a task's env type, params and config.

    ``env_type`` is the plugin's :attr:`~curriculum_rl.registry.TaskPlugin.env_type` (its env
    class), pickled by reference, so worker processes import only that task's module (not the
    plugin object, whose other fields need not pickle).
    """

    env_type: Callable[..., BatchedEnv]
    params: Any
    env_config: Any

    def __call__(self, num_envs: int, seed: int) -> BatchedEnv:
        return self.env_type(num_envs, self.params, self.env_config, seed)
