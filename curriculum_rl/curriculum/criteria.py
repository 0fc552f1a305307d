"""Promotion criteria: decide, after each evaluation, whether the current stage is mastered.

A criterion sees the latest metrics (``eval/solved_fraction``, ``train/episode_return``, ...)
and the number of frames collected in the current stage. It is stateful (smoothing windows,
best values) and serialisable, so a resumed run decides exactly as the original would have.

Built-ins: :class:`MetricThreshold`, :class:`Plateau`, :class:`FrameBudget`, :class:`AnyOf`,
:class:`AllOf`; :func:`criterion_from_config` builds any of them from plain data (YAML).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable


@dataclass(frozen=True)
class Decision:
    """The outcome of one criterion update.

    Attributes:
        promote: the stage is mastered.
        reason: human-readable cause when ``promote`` (e.g. ``eval/solved_fraction 0.93 >= 0.9``).
        metric: the metric that decided, if any, and its (smoothed) value.
        value: that value.
    """

    promote: bool
    reason: str = ""
    metric: str | None = None
    value: float | None = None


STAY = Decision(False)


@runtime_checkable
class PromotionCriterion(Protocol):
    """The interface every criterion implements; plugins may bring their own."""

    def update(self, metrics: Mapping[str, float], frames_in_stage: int) -> Decision:
        """Take the metrics of one evaluation and decide."""

    def reset(self) -> None:
        """Forget all history (called when a stage starts)."""

    def state_dict(self) -> dict[str, Any]:
        """The criterion's mutable state, as plain data."""

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""

    def describe(self) -> str:
        """One line for the stage table."""

    # Optional: ``progress(frames_in_stage) -> str``, how far the stage is from promotion (the
    # progress bar and ``curriculum-rl status`` show it; see :func:`criterion_progress`).


def _finite(metrics: Mapping[str, float], key: str) -> float | None:
    value = metrics.get(key)
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


class MetricThreshold:
    """Promote when the mean of the last ``window`` values of ``metric`` crosses ``threshold``.

    Args:
        metric: metric key, e.g. ``eval/solved_fraction``.
        threshold: value the smoothed metric must reach.
        window: number of most recent evaluations averaged (the window must be full).
        min_frames: frames that must have been collected in the stage before promotion.
        mode: ``"max"`` (reach at least) or ``"min"`` (fall to at most).
    """

    def __init__(
        self,
        metric: str,
        threshold: float,
        window: int = 1,
        min_frames: int = 0,
        mode: str = "max",
    ) -> None:
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        if mode not in ("max", "min"):
            raise ValueError(f"mode must be 'max' or 'min', got {mode!r}")
        self.metric, self.threshold, self.window = metric, float(threshold), int(window)
        self.min_frames, self.mode = int(min_frames), mode
        self._values: deque[float] = deque(maxlen=self.window)

    def update(self, metrics: Mapping[str, float], frames_in_stage: int) -> Decision:
        value = _finite(metrics, self.metric)
        if value is None:
            return STAY
        self._values.append(value)
        if len(self._values) < self.window or frames_in_stage < self.min_frames:
            return STAY
        smoothed = sum(self._values) / len(self._values)
        reached = smoothed >= self.threshold if self.mode == "max" else smoothed <= self.threshold
        if not reached:
            return STAY
        op = ">=" if self.mode == "max" else "<="
        return Decision(
            True,
            f"{self.metric} {smoothed:.4g} {op} {self.threshold:g} (mean of {self.window})",
            self.metric,
            smoothed,
        )

    def reset(self) -> None:
        self._values.clear()

    def state_dict(self) -> dict[str, Any]:
        return {"values": list(self._values)}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self._values = deque((float(v) for v in state["values"]), maxlen=self.window)

    def progress(self, frames_in_stage: int) -> str:
        name = self.metric.rsplit("/", 1)[-1]
        mean = f"{sum(self._values) / len(self._values):.3g}" if self._values else "-"
        text = f"{name} {mean}/{self.threshold:g}"
        if self.window > 1:
            text += f", window {len(self._values)}/{self.window}"
        if self.min_frames:
            text += f", min frames {_fmt_frames(frames_in_stage)}/{_fmt_frames(self.min_frames)}"
        return text

    def describe(self) -> str:
        op = ">=" if self.mode == "max" else "<="
        extra = f", window {self.window}" if self.window > 1 else ""
        extra += f", min {_fmt_frames(self.min_frames)} frames" if self.min_frames else ""
        return f"{self.metric} {op} {self.threshold:g}{extra}"


class Plateau:
    """Promote when ``metric`` has not improved by ``min_delta`` for ``patience`` evaluations.

    Args:
        metric: metric key.
        patience: evaluations without improvement before promotion.
        min_delta: smallest change that counts as an improvement.
        min_frames: frames in the stage before promotion.
        mode: ``"max"`` if larger is better, ``"min"`` otherwise.
    """

    def __init__(
        self,
        metric: str,
        patience: int,
        min_delta: float = 0.0,
        min_frames: int = 0,
        mode: str = "max",
    ) -> None:
        if patience < 1:
            raise ValueError(f"patience must be >= 1, got {patience}")
        if mode not in ("max", "min"):
            raise ValueError(f"mode must be 'max' or 'min', got {mode!r}")
        self.metric, self.patience, self.min_delta = metric, int(patience), float(min_delta)
        self.min_frames, self.mode = int(min_frames), mode
        self.reset()

    def update(self, metrics: Mapping[str, float], frames_in_stage: int) -> Decision:
        value = _finite(metrics, self.metric)
        if value is None:
            return STAY
        sign = 1.0 if self.mode == "max" else -1.0
        if self.best is None or sign * (value - self.best) > self.min_delta:
            self.best, self.stale = value, 0
        else:
            self.stale += 1
        if self.stale >= self.patience and frames_in_stage >= self.min_frames:
            return Decision(
                True,
                f"{self.metric} plateaued at {self.best:.4g} for {self.stale} evals",
                self.metric,
                self.best,
            )
        return STAY

    def reset(self) -> None:
        self.best: float | None = None
        self.stale = 0

    def state_dict(self) -> dict[str, Any]:
        return {"best": self.best, "stale": self.stale}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.best, self.stale = state["best"], int(state["stale"])

    def progress(self, frames_in_stage: int) -> str:
        best = "-" if self.best is None else f"{self.best:.3g}"
        name = self.metric.rsplit("/", 1)[-1]
        return f"{name} best {best}, {self.stale}/{self.patience} evals without improvement"

    def describe(self) -> str:
        return f"{self.metric} plateau ({self.patience} evals, delta {self.min_delta:g})"


class FrameBudget:
    """Promote once ``frames`` frames have been collected in the stage."""

    def __init__(self, frames: int) -> None:
        if frames < 0:
            raise ValueError(f"frames must be >= 0, got {frames}")
        self.frames = int(frames)

    def update(self, metrics: Mapping[str, float], frames_in_stage: int) -> Decision:
        if frames_in_stage >= self.frames:
            return Decision(True, f"frame budget {_fmt_frames(self.frames)} spent")
        return STAY

    def reset(self) -> None:
        pass

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        pass

    def progress(self, frames_in_stage: int) -> str:
        return f"budget {_fmt_frames(frames_in_stage)}/{_fmt_frames(self.frames)}"

    def describe(self) -> str:
        return f"{_fmt_frames(self.frames)} frames"


class _Composite:
    _joiner = ""

    def __init__(self, criteria: Sequence[PromotionCriterion]) -> None:
        if not criteria:
            raise ValueError(f"{type(self).__name__} needs at least one criterion")
        self.criteria = list(criteria)

    def _decisions(self, metrics: Mapping[str, float], frames: int) -> list[Decision]:
        # Every child sees every evaluation, so windows stay in step whatever fires first.
        return [c.update(metrics, frames) for c in self.criteria]

    def reset(self) -> None:
        for c in self.criteria:
            c.reset()

    def state_dict(self) -> dict[str, Any]:
        return {"children": [c.state_dict() for c in self.criteria]}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        for c, s in zip(self.criteria, state["children"], strict=True):
            c.load_state_dict(s)

    def describe(self) -> str:
        return f" {self._joiner} ".join(f"({c.describe()})" for c in self.criteria)

    def progress(self, frames_in_stage: int) -> str:
        sep = " | " if self._joiner == "or" else " & "
        return sep.join(criterion_progress(c, frames_in_stage) for c in self.criteria)


class AnyOf(_Composite):
    """Promote when any child criterion does (e.g. threshold reached or budget spent)."""

    _joiner = "or"

    def update(self, metrics: Mapping[str, float], frames_in_stage: int) -> Decision:
        decisions = self._decisions(metrics, frames_in_stage)
        return next((d for d in decisions if d.promote), STAY)


class AllOf(_Composite):
    """Promote when every child criterion does in the same evaluation."""

    _joiner = "and"

    def update(self, metrics: Mapping[str, float], frames_in_stage: int) -> Decision:
        decisions = self._decisions(metrics, frames_in_stage)
        if all(d.promote for d in decisions):
            first = next((d for d in decisions if d.metric), decisions[0])
            return Decision(True, "; ".join(d.reason for d in decisions), first.metric, first.value)
        return STAY


class Never:
    """Never promote: the last stage of a run that trains to its frame budget."""

    def update(self, metrics: Mapping[str, float], frames_in_stage: int) -> Decision:
        return STAY

    def reset(self) -> None:
        pass

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        pass

    def progress(self, frames_in_stage: int) -> str:
        return f"last stage, {_fmt_frames(frames_in_stage)} frames (trains to the run's budget)"

    def describe(self) -> str:
        return "never (train to the run's budget)"


def criterion_progress(criterion: PromotionCriterion, frames_in_stage: int) -> str:
    """How far a stage is from promotion, e.g. ``solved_fraction 0.62/0.85, window 2/3, min
    frames 400k/1M | budget 3.1M/10M`` (a criterion without ``progress``: its description)."""
    progress = getattr(criterion, "progress", None)
    return progress(frames_in_stage) if callable(progress) else criterion.describe()


def _fmt_frames(frames: int) -> str:
    for unit, scale in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if frames >= scale:
            return f"{frames / scale:.3g}{unit}"
    return str(frames)


_KINDS = {"threshold": MetricThreshold, "plateau": Plateau, "frame_budget": FrameBudget}


def criterion_from_config(config: Mapping[str, Any]) -> PromotionCriterion:
    """Build a criterion from plain data, as written in YAML.

    Examples::

        {"threshold": {"metric": "eval/solved_fraction", "threshold": 0.9, "window": 3}}
        {"frame_budget": {"frames": 5_000_000}}
        {"any": [{"threshold": {...}}, {"frame_budget": {"frames": 10_000_000}}]}
        {"never": {}}
    """
    if len(config) != 1:
        raise ValueError(
            f"a criterion config has exactly one key (its kind), got {sorted(config)}; kinds: "
            f"{sorted([*_KINDS, 'any', 'all', 'never'])}"
        )
    ((kind, body),) = config.items()
    if kind in ("any", "all"):
        children = [criterion_from_config(c) for c in body]
        return AnyOf(children) if kind == "any" else AllOf(children)
    if kind == "never":
        return Never()
    if kind not in _KINDS:
        raise ValueError(
            f"unknown criterion kind {kind!r}; kinds: {sorted([*_KINDS, 'any', 'all', 'never'])}"
        )
    kwargs = dict(body or {})
    for key in ("min_frames", "frames"):
        if key in kwargs:
            kwargs[key] = int(float(kwargs[key]))  # YAML writes 5e6 as a float or a string
    try:
        return _KINDS[kind](**kwargs)
    except TypeError as exc:
        raise ValueError(f"bad arguments for criterion {kind!r}: {exc}") from exc
