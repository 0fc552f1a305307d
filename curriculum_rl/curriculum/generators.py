"""Stage generators: build stage lists from a few parameters or from plain data (YAML).

Two building blocks serve every task:

* :func:`stages_from_entries` turns a list of plain-data entries into stages. Each entry names
  the params fields it changes relative to the *previous* stage (as the reference's hand-edited
  per-step configs did), its algorithm overrides and optionally its promotion criterion.
* :func:`sds_shape` is the generic static-to-dynamic stabilisation shape: hold at random phases →
  move with rising speed from random phases → rising speed from the fixed start → randomised
  targets → randomised physics → the final task. What "phase", "speed" and "randomisation" mean
  is the task's business, supplied as an :class:`SDSKnobs` object.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from curriculum_rl.curriculum.criteria import (
    AnyOf,
    FrameBudget,
    MetricThreshold,
    Never,
    PromotionCriterion,
    criterion_from_config,
)
from curriculum_rl.curriculum.stage import Stage, replace_params


@dataclass(frozen=True)
class PromotionDefaults:
    """The criterion a generated stage gets unless its entry says otherwise.

    Promote when the mean of the last ``window`` evaluations of ``metric`` reaches
    ``threshold`` after at least ``min_frames`` frames, or when ``max_frames`` are spent.
    """

    metric: str = "eval/solved_fraction"
    threshold: float = 0.9
    window: int = 3
    min_frames: int = 0
    max_frames: int | None = None

    def build(self, **changes: Any) -> PromotionCriterion:
        """The criterion, with some fields replaced (e.g. a stage-specific threshold)."""
        values = {**self.__dict__, **changes}
        threshold = MetricThreshold(
            values["metric"],
            values["threshold"],
            window=int(values["window"]),
            min_frames=int(float(values["min_frames"])),
        )
        if values["max_frames"] is None:
            return threshold
        return AnyOf([threshold, FrameBudget(int(float(values["max_frames"])))])


_ENTRY_KEYS = {"name", "params", "algo", "promote", "transition", "description"}


def stages_from_entries(
    entries: Sequence[Mapping[str, Any]],
    base_params: Any,
    promotion: PromotionDefaults,
    final_criterion: PromotionCriterion | None = None,
) -> list[Stage]:
    """Build stages from plain data; params changes accumulate from stage to stage.

    Args:
        entries: one mapping per stage with keys ``name`` (required), ``params`` (changed
            fields), ``algo`` (overrides), ``promote`` (either a full criterion config such as
            ``{"threshold": {...}}`` / ``{"any": [...]}``, or changes to ``promotion`` such as
            ``{"threshold": 0.95, "max_frames": 5e6}``), ``transition``, ``description``.
        base_params: the task's params the first stage's changes apply to.
        promotion: the default criterion of each stage.
        final_criterion: criterion of the last stage when its entry gives none (default: the
            ``promotion`` criterion).
    """
    stages: list[Stage] = []
    params = base_params
    for i, entry in enumerate(entries):
        unknown = set(entry) - _ENTRY_KEYS
        if unknown:
            raise ValueError(
                f"stage entry {i} ({entry.get('name', '?')}): unknown key(s) {sorted(unknown)}; "
                f"allowed: {sorted(_ENTRY_KEYS)}"
            )
        if "name" not in entry:
            raise ValueError(f"stage entry {i} has no 'name'")
        params = replace_params(params, entry.get("params") or {})
        promote = entry.get("promote")
        is_last = i == len(entries) - 1
        if promote is None:
            criterion = final_criterion if (is_last and final_criterion) else promotion.build()
        else:
            criterion = _criterion(promote, promotion)
        stages.append(
            Stage(
                name=str(entry["name"]),
                params=params,
                criterion=criterion,
                algo=dict(entry.get("algo") or {}),
                transition=dict(entry.get("transition") or {}),
                description=str(entry.get("description", "")),
            )
        )
    return stages


def _criterion(promote: Mapping[str, Any], defaults: PromotionDefaults) -> PromotionCriterion:
    kinds = {"threshold", "plateau", "frame_budget", "any", "all", "never"}
    if (
        len(promote) == 1
        and next(iter(promote)) in kinds
        and isinstance(next(iter(promote.values())), (Mapping, list, type(None)))
    ):
        return criterion_from_config(promote)
    unknown = set(promote) - set(PromotionDefaults.__dataclass_fields__)
    if unknown:
        raise ValueError(
            f"unknown promotion field(s) {sorted(unknown)}; either a criterion config with one "
            f"key of {sorted(kinds)}, or changes to "
            f"{sorted(PromotionDefaults.__dataclass_fields__)}"
        )
    return defaults.build(**promote)


class SDSKnobs(Protocol):
    """What a task's phase, speed and randomisation mean, for :func:`sds_shape`.

    Each method returns a new params instance derived from ``params``.
    """

    def hold(self, params: Any) -> Any:
        """Keep the object still at a configuration along the trajectory (no motion)."""

    def speed(self, params: Any, value: Any) -> Any:
        """Move along the trajectory at speed ``value`` (task-defined, e.g. a period)."""

    def random_phase(self, params: Any, enabled: bool) -> Any:
        """Start episodes at random phases of the trajectory (``True``) or the fixed start."""

    def randomise_targets(self, params: Any, level: Any) -> Any:
        """Randomise the targets (e.g. their start offset) to ``level``."""

    def randomise_physics(self, params: Any, level: Any) -> Any:
        """Randomise the physics (masses, sizes, frictions) to ``level``."""

    def final(self, params: Any) -> Any:
        """The target task itself."""


def sds_shape(
    knobs: SDSKnobs,
    base_params: Any,
    promotion: PromotionDefaults,
    *,
    random_phase_speeds: Sequence[Any],
    fixed_start_speeds: Sequence[Any],
    target_levels: Sequence[Any] = (),
    physics_levels: Sequence[Any] = (),
    include_hold: bool = True,
    include_final: bool = True,
    adjust: Mapping[int | str, Mapping[str, Any]] | None = None,
    after_final: Sequence[Mapping[str, Any]] = (),
    final_criterion: PromotionCriterion | None = None,
) -> list[Stage]:
    """The generic SDS stage list.

    hold (random phase) → speeds from random phases → speeds from the fixed start → target
    randomisation levels → physics randomisation levels → the final task → ``after_final``
    refinements. Stages are numbered from 1 in that order (``01_hold``, ``02_speed_30_rp``...).
    Leaving parts out gives the ablations: no hold and only the final speed from random phases
    is "location only"; no hold and only fixed-start speeds is "speed only".

    Args:
        knobs: the task's meaning of phase, speed and randomisation.
        base_params: the params the first stage derives from.
        promotion: default criterion of every stage.
        random_phase_speeds: speeds trained from random phases (after the hold).
        fixed_start_speeds: speeds trained from the task's fixed start.
        target_levels: target-randomisation levels, in order.
        physics_levels: physics-randomisation levels, in order.
        include_hold: start with the static hold.
        include_final: add the final task after the randomisation stages.
        adjust: stage number (1-based) or name -> an entry with extra ``params`` changes
            (carried into later stages, like the knobs' own changes), ``algo`` overrides,
            ``promote`` (criterion changes), ``transition`` or ``description`` — for lineages
            that do not follow the shape exactly.
        after_final: further stages after the final one, as :func:`stages_from_entries`
            entries whose params changes accumulate from the final stage on.
        final_criterion: criterion of the very last stage (default: ``promotion``).
    """
    plan: list[tuple[str, Any, str]] = []  # (label, how to derive params, description)
    if include_hold:
        plan.append(
            (
                "hold",
                lambda p: knobs.hold(knobs.random_phase(p, True)),
                "hold still, starting at random phases",
            )
        )
    for v in random_phase_speeds:
        plan.append(
            (
                f"speed_{_label(v)}_rp",
                lambda p, v=v: knobs.speed(knobs.random_phase(p, True), v),
                f"speed {v}, random phases",
            )
        )
    for v in fixed_start_speeds:
        plan.append(
            (
                f"speed_{_label(v)}",
                lambda p, v=v: knobs.speed(knobs.random_phase(p, False), v),
                f"speed {v}, fixed start",
            )
        )
    for level in target_levels:
        plan.append(
            (
                f"targets_{_label(level)}",
                lambda p, lv=level: knobs.randomise_targets(p, lv),
                f"target randomisation {level}",
            )
        )
    for level in physics_levels:
        plan.append(
            (
                f"physics_{_label(level)}",
                lambda p, lv=level: knobs.randomise_physics(p, lv),
                f"physics randomisation {level}",
            )
        )
    if include_final:
        plan.append(("final", knobs.final, "the target task"))
    if not plan:
        raise ValueError("sds_shape produced no stages; give speeds or keep hold/final")
    adjust = dict(adjust or {})
    stages: list[Stage] = []
    params = base_params
    for number, (label, derive, description) in enumerate(plan, start=1):
        name = f"{number:02d}_{label}"
        extra = dict(adjust.pop(number, None) or adjust.pop(name, None) or {})
        params = replace_params(derive(params), extra.get("params") or {})
        promote = extra.get("promote")
        stages.append(
            Stage(
                name,
                params,
                _criterion(promote, promotion) if promote else promotion.build(),
                algo=dict(extra.get("algo") or {}),
                transition=dict(extra.get("transition") or {}),
                description=str(extra.get("description", description)),
            )
        )
    if adjust:
        raise ValueError(
            f"adjust names stages that do not exist: {sorted(map(str, adjust))}; "
            f"stages: {[s.name for s in stages]}"
        )
    if after_final:
        entries = [
            {**e, "name": f"{len(stages) + i:02d}_{e['name']}"}
            for i, e in enumerate(after_final, start=1)
        ]
        stages += stages_from_entries(entries, params, promotion)
    if final_criterion is not None:
        stages[-1].criterion = final_criterion
    return stages


def _label(value: Any) -> str:
    if isinstance(value, (tuple, list)):
        return "-".join(_label(v) for v in value)
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def single_stage(
    name: str, params: Any, criterion: PromotionCriterion | None = None
) -> list[Stage]:
    """A one-stage curriculum: train on ``params`` from the start (the ``none`` ablation)."""
    return [Stage(name, params, criterion or Never(), description="no curriculum")]
