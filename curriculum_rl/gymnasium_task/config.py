"""What a gymnasium-backed task is made of: the env id, its knobs, and where its metrics come from.

A *knob* is one stage parameter of the curriculum. Each knob says how it reaches the envs, in one
of the three ways gymnasium envs take settings:

* ``kwarg``: a constructor keyword of ``gymnasium.make`` (the env is rebuilt at its next episode
  start when a stage changes it);
* ``reset``: an entry of ``reset(options=...)``;
* ``attribute``: an attribute of the unwrapped env, set before each episode start; ``key`` may be
  a dotted path (``model.opt.gravity``), and numpy arrays are written in place.

Metrics are reduced per episode from ``info`` keys the user names (``is_success``, MyoSuite's
``solved``, ...), or are ``survived``: 1 when the episode ran to its step limit without
terminating (balance and locomotion tasks).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

VIA = ("kwarg", "reset", "attribute")
SOURCES = ("info", "survived")
REDUCTIONS = ("last", "mean", "sum", "max", "min")
VECTORIZATIONS = ("sync", "async")


@dataclass
class KnobSpec:
    """One stage parameter and the way it reaches the env."""

    # `kwarg` (constructor keyword; the env is rebuilt), `reset` (reset option) or `attribute`
    # (set on the unwrapped env).
    via: str = "kwarg"
    # Value when no stage sets it (null: a kwarg/option is then not passed, an attribute is left).
    default: Any = None
    # The keyword, option key or (dotted) attribute path; null = the knob's own name.
    key: str | None = None


@dataclass
class EpisodeMetric:
    """A per-episode statistic taken from the env's ``info`` (or from how its episode ended)."""

    # The info key whose step values are reduced over the episode (`is_success`, `solved`, ...);
    # null: the metric is `survived`.
    key: str | None = None
    # `info` (reduce `key`) or `survived` (1 if the episode reached its step limit without
    # terminating, else 0); null: `info` when a key is given, else `survived`.
    source: str | None = None
    # How the episode's step values become one number: last, mean, sum, max or min.
    reduce: str = "last"
    # Optional threshold: the metric is 1 where the reduced value is above it, else 0.
    above: float | None = None
    # Optional threshold: the metric is 1 where the reduced value is below it, else 0.
    below: float | None = None

    @property
    def kind(self) -> str:
        """``info`` or ``survived``."""
        return self.source or ("info" if self.key else "survived")


@dataclass
class GymEnvConfig:
    """Run-wide options of a gymnasium-backed task (``task.env.*``)."""

    # The registered gymnasium id (`module:Id` imports `module` first, which may register it).
    id: str = "InvertedDoublePendulum-v5"
    # Constructor keywords every env gets (stage knobs with `via: kwarg` override them).
    kwargs: dict[str, Any] = field(default_factory=dict)
    # The curriculum's stage parameters: name -> how it reaches the env and its default.
    knobs: dict[str, KnobSpec] = field(default_factory=dict)
    # The success metric curricula promote on (logged as `success`).
    success: EpisodeMetric = field(default_factory=EpisodeMetric)
    # Further per-episode metrics, logged under their names.
    metrics: dict[str, EpisodeMetric] = field(default_factory=dict)
    # Step limit of an episode (null: the env's registered max_episode_steps).
    max_episode_steps: int | None = None
    # `sync`: all envs in the process that steps them (the trainer's, or each collector
    # worker's); `async`: one subprocess per env (gymnasium's AsyncVectorEnv), for envs whose
    # step costs far more than the inter-process round trip.
    vectorization: str = "sync"

    def __post_init__(self) -> None:
        check_config(self)


def check_config(config: GymEnvConfig) -> None:
    """Raise ``ValueError`` naming the key and the choices for any invalid field."""
    if config.vectorization not in VECTORIZATIONS:
        raise ValueError(
            f"task.env.vectorization={config.vectorization!r}; choices: {', '.join(VECTORIZATIONS)}"
        )
    if config.max_episode_steps is not None and config.max_episode_steps < 1:
        raise ValueError(f"task.env.max_episode_steps={config.max_episode_steps}; must be >= 1")
    for name, knob in config.knobs.items():
        if not name.isidentifier():
            raise ValueError(
                f"task.env.knobs: {name!r} is not a valid knob name (a Python identifier); "
                "give the env's own name as `key`"
            )
        if knob.via not in VIA:
            raise ValueError(f"task.env.knobs.{name}.via={knob.via!r}; choices: {', '.join(VIA)}")
    for name, metric in {"success": config.success, **config.metrics}.items():
        where = "task.env.success" if name == "success" else f"task.env.metrics.{name}"
        if metric.kind not in SOURCES:
            raise ValueError(f"{where}.source={metric.source!r}; choices: {', '.join(SOURCES)}")
        if metric.kind == "info" and not metric.key:
            raise ValueError(f"{where}: source 'info' needs the info key (`key`)")
        if metric.kind == "survived" and metric.key:
            raise ValueError(
                f"{where}: source 'survived' takes no info key (key={metric.key!r}); "
                "drop one of them"
            )
        if metric.reduce not in REDUCTIONS:
            raise ValueError(f"{where}.reduce={metric.reduce!r}; choices: {', '.join(REDUCTIONS)}")
        if metric.above is not None and metric.below is not None:
            raise ValueError(f"{where}: give `above` or `below`, not both")
    reserved = {"success", "episode_return", "episode_length", "unstable", "condition"}
    clash = sorted(set(config.metrics) & reserved)
    if clash:
        raise ValueError(f"task.env.metrics: {clash} are reserved names; rename them")
