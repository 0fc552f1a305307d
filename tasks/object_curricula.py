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
:func:`sds` and :func:`range_only` build the stage lists; each task wraps them with its own
defaults and final task. Each stage promotes when the mean of ``window`` evaluations of the
solved fraction reaches ``threshold`` after ``min_frames``, or after ``max_frames``; the final
task trains to the run's frame budget.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from curriculum_rl import PromotionDefaults, Stage, sds_shape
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


def sds(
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


def range_only(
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
