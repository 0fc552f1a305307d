"""The curricula the MyoHand object tasks (``reorient``, ``pen``) share: SDS and a range ablation.

The generic SDS shape lives in the core (:func:`curriculum_rl.sds_shape`); :class:`ObjectKnobs`
says what its words mean for an object turned to a goal orientation. The "trajectory" is the
rotation from the object's default start to the goal:

* phase -- where along that rotation the object starts: random phases are RSI starts a U(0, 1)
  fraction of the way from the goal back to the default pose; the fixed start is the default
  pose (the task itself);
* hold -- start on the goal (RSI distance 0) and keep it there: the object starts at goal
  orientations, i.e. intermediate orientations between the default pose and the task's range;
* speed -- how far the goal turns: the Euler-angle range ``goal_rot = (-v, v)`` (rad);
* target and physics randomisation -- task-specific (identities here; a task without them
  leaves the stages that would use them out).

The params must have ``goal_rot``, ``rsi_probability``, ``rsi_distance`` and ``weight_*`` fields.
:func:`sds_stages` and :func:`range_only_stages` build the stage lists; :func:`task_curricula`
makes a task's ``sds``, ``range_only`` and ``none`` curricula from its knobs (with its final task)
and default rotation ranges. Each stage promotes when the mean of ``window`` evaluations of the
solved fraction reaches ``threshold`` after ``min_frames``, or after ``max_frames``; the final
task trains to the run's frame budget.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

from curriculum_rl import PromotionDefaults, Stage, sds_shape, single_stage
from curriculum_rl.curriculum.criteria import Never

METRIC = "eval/solved_fraction"


@dataclasses.dataclass(frozen=True)
class ObjectKnobs:
    """An object task's meaning of the SDS words (see the module docstring).

    Attributes:
        rsi_probability: P(RSI start) in the random-phase stages.
        target: the final task (its weights are replaced by those of the stage before it).
    """

    rsi_probability: float = 1.0
    target: Any = None

    def hold(self, p: Any) -> Any:
        return dataclasses.replace(p, rsi_distance=(0.0, 0.0))

    def speed(self, p: Any, value: Any) -> Any:
        v = float(value)
        return dataclasses.replace(p, goal_rot=(-v, v))

    def random_phase(self, p: Any, enabled: bool) -> Any:
        if not enabled:
            return dataclasses.replace(p, rsi_probability=0.0)
        return dataclasses.replace(p, rsi_probability=self.rsi_probability, rsi_distance=(0.0, 1.0))

    def randomise_targets(self, p: Any, level: Any) -> Any:
        del level  # no target randomisation unless the task defines one
        return p

    def randomise_physics(self, p: Any, level: Any) -> Any:
        del level  # no physics randomisation unless the task defines one
        return p

    def final(self, p: Any) -> Any:
        keep = {
            f.name: getattr(p, f.name)
            for f in dataclasses.fields(p)
            if f.name.startswith("weight_")
        }
        return dataclasses.replace(self.target, **keep)


def promotion(threshold: float, window: int, min_frames: int, max_frames: int) -> PromotionDefaults:
    """The promotion rule of every stage but the last (see the module docstring)."""
    return PromotionDefaults(
        METRIC, float(threshold), int(window), int(min_frames), int(max_frames)
    )


def sds_stages(
    knobs: ObjectKnobs,
    rotation_ranges: Sequence[float],
    fixed_start_ranges: Sequence[float] | None,
    threshold: float,
    window: int,
    min_frames: int,
    max_frames: int,
) -> list[Stage]:
    """Static-to-dynamic stabilisation from ``knobs.target`` (the final task).

    Args:
        knobs: the task's knobs (with its final task and RSI probability).
        rotation_ranges: goal-rotation ranges (rad) trained from random phases after the hold.
        fixed_start_ranges: ranges trained from the default start before the final task
            (``None``: all of ``rotation_ranges`` but the last, which the final task repeats).
        threshold: promotion threshold on the mean eval solved fraction.
        window: evaluations averaged for promotion.
        min_frames: frames every stage trains at least.
        max_frames: a stage is promoted after this many frames whatever its score.
    """
    ranges = [float(v) for v in rotation_ranges]
    fixed = ranges[:-1] if fixed_start_ranges is None else [float(v) for v in fixed_start_ranges]
    stages = sds_shape(
        knobs,
        knobs.target,
        promotion(threshold, window, min_frames, max_frames),
        random_phase_speeds=ranges,
        fixed_start_speeds=fixed,
    )
    stages[-1].criterion = Never()  # the final task trains to the run's frame budget
    return stages


def range_only_stages(
    knobs: ObjectKnobs,
    rotation_ranges: Sequence[float],
    threshold: float,
    window: int,
    min_frames: int,
    max_frames: int,
) -> list[Stage]:
    """Ablation: growing goal-rotation ranges from the default start, no hold and no RSI."""
    stages = sds_shape(
        knobs,
        knobs.target,
        promotion(threshold, window, min_frames, max_frames),
        random_phase_speeds=[],
        fixed_start_speeds=[float(v) for v in rotation_ranges],
        include_hold=False,
    )
    stages[-1].criterion = Never()
    return stages


class TaskCurricula(NamedTuple):
    """An object task's curricula (see :func:`task_curricula`)."""

    sds: Callable[..., list[Stage]]
    range_only: Callable[..., list[Stage]]
    none: Callable[[], list[Stage]]


def task_curricula(
    knobs_type: type[ObjectKnobs],
    sds_ranges: Sequence[float],
    range_only_ranges: Sequence[float],
) -> TaskCurricula:
    """The ``sds``, ``range_only`` and ``none`` curricula of an object task.

    Args:
        knobs_type: the task's knobs; the default of their ``target`` is the final task.
        sds_ranges: the default goal-rotation ranges (rad) :func:`sds_stages` trains from
            random phases after the hold.
        range_only_ranges: the default ranges of the ablation, before the final task.

    The curricula's parameters are what ``curriculum.params`` may set. They belong to the
    module of ``knobs_type`` (the task's curricula module), which binds them by name.
    """

    def sds(
        rotation_ranges: Sequence[float] = tuple(sds_ranges),
        fixed_start_ranges: Sequence[float] | None = None,
        threshold: float = 0.6,
        window: int = 3,
        min_frames: int = 200_000,
        max_frames: int = 3_000_000,
        rsi_probability: float = 1.0,
    ) -> list[Stage]:
        """Static-to-dynamic stabilisation: hold, random phases, default start, final task
        (arguments: :func:`sds_stages`; ``rsi_probability``: P(RSI start) in the random-phase
        stages, the rest start at default)."""
        knobs = knobs_type(rsi_probability=rsi_probability)
        return sds_stages(
            knobs, rotation_ranges, fixed_start_ranges, threshold, window, min_frames, max_frames
        )

    def range_only(
        rotation_ranges: Sequence[float] = tuple(range_only_ranges),
        threshold: float = 0.6,
        window: int = 3,
        min_frames: int = 200_000,
        max_frames: int = 3_000_000,
    ) -> list[Stage]:
        """Ablation: growing goal-rotation ranges from the default start, no hold and no RSI."""
        return range_only_stages(
            knobs_type(), rotation_ranges, threshold, window, min_frames, max_frames
        )

    def none() -> list[Stage]:
        """No curriculum: the paper's task from the start."""
        return single_stage("final", knobs_type().target)

    curricula = TaskCurricula(sds, range_only, none)
    for generator in curricula:
        generator.__module__ = knobs_type.__module__
        generator.__qualname__ = generator.__name__
    return curricula
