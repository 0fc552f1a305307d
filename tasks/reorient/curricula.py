"""Die-reorientation curricula: SDS (the default), a rotation-range-only ablation, and none.

The generic SDS shape lives in the core (:func:`curriculum_rl.sds_shape`); :class:`ReorientKnobs`
says what its words mean here. The "trajectory" is the rotation from the die's default start to
the goal orientation:

* phase -- where along that rotation the die starts: random phases are RSI starts a U(0, 1)
  fraction of the way from the goal back to the default pose; the fixed start is the default
  pose (the task itself);
* hold -- start on the goal (RSI distance 0) and keep it there: the die sits still at goal
  orientations, i.e. intermediate orientations between the default pose and the task's range;
* speed -- how far the goal turns: the Euler-angle range ``goal_rot = (-v, v)`` (rad);
* target randomisation -- the goal position range (m, per axis; the paper's task has none);
* physics randomisation -- the fraction of MyoSuite P2's die size, mass and friction ranges.

``sds`` with its defaults: hold at goals within +-pi/4 (the paper's range), then goals within
+-pi/8 and +-pi/4 from random phases, then +-pi/8 from the default start, then the reference
task (+-pi/4 from the default start). Each stage promotes when the mean of ``window`` evaluations
of the solved fraction reaches ``threshold`` after ``min_frames``, or after ``max_frames``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from curriculum_rl import PromotionDefaults, Stage, sds_shape, single_stage
from curriculum_rl.curriculum.criteria import Never
from curriculum_rl_tasks.reorient.params import (
    MYOSUITE_P2,
    NOMINAL_MASS,
    PAPER,
    ReorientParams,
)

PI = math.pi
METRIC = "eval/solved_fraction"
# The rotation ranges (rad) the default SDS trains before the paper's +-pi/4.
SDS_RANGES = (PI / 8, PI / 4)


@dataclasses.dataclass(frozen=True)
class ReorientKnobs:
    """The die task's meaning of the SDS words (see the module docstring).

    Attributes:
        rsi_probability: P(RSI start) in the random-phase stages.
        target: the final task (its weights are replaced by those of the stage before it).
    """

    rsi_probability: float = 1.0
    target: ReorientParams = PAPER

    def hold(self, p: ReorientParams) -> ReorientParams:
        return dataclasses.replace(p, rsi_distance=(0.0, 0.0))

    def speed(self, p: ReorientParams, value: Any) -> ReorientParams:
        v = float(value)
        return dataclasses.replace(p, goal_rot=(-v, v))

    def random_phase(self, p: ReorientParams, enabled: bool) -> ReorientParams:
        if not enabled:
            return dataclasses.replace(p, rsi_probability=0.0)
        return dataclasses.replace(p, rsi_probability=self.rsi_probability, rsi_distance=(0.0, 1.0))

    def randomise_targets(self, p: ReorientParams, level: Any) -> ReorientParams:
        v = float(level)
        return dataclasses.replace(p, rsi_probability=0.0, goal_pos=(-v, v))

    def randomise_physics(self, p: ReorientParams, level: Any) -> ReorientParams:
        level = float(level)
        full = MYOSUITE_P2
        mass = (
            NOMINAL_MASS + level * (full.mass[0] - NOMINAL_MASS),
            NOMINAL_MASS + level * (full.mass[1] - NOMINAL_MASS),
        )
        return dataclasses.replace(
            p,
            size_change=level * full.size_change,
            mass=mass,
            friction_delta=tuple(level * d for d in full.friction_delta),
        )

    def final(self, p: ReorientParams) -> ReorientParams:
        keep = {
            f.name: getattr(p, f.name)
            for f in dataclasses.fields(p)
            if f.name.startswith("weight_")
        }
        return dataclasses.replace(self.target, **keep)


def _promotion(
    threshold: float, window: int, min_frames: int, max_frames: int
) -> PromotionDefaults:
    return PromotionDefaults(
        METRIC, float(threshold), int(window), int(min_frames), int(max_frames)
    )


def sds(
    rotation_ranges: Sequence[float] = SDS_RANGES,
    fixed_start_ranges: Sequence[float] | None = None,
    threshold: float = 0.6,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 3_000_000,
    rsi_probability: float = 1.0,
) -> list[Stage]:
    """Static-to-dynamic stabilisation for the die.

    Args:
        rotation_ranges: goal-rotation ranges (rad) trained from random phases after the hold.
        fixed_start_ranges: ranges trained from the default start before the final task
            (default: all of ``rotation_ranges`` but the last, which the final task repeats).
        threshold: promotion threshold on the mean eval solved fraction.
        window: evaluations averaged for promotion.
        min_frames: frames every stage trains at least.
        max_frames: a stage is promoted after this many frames whatever its score.
        rsi_probability: P(RSI start) in the random-phase stages (the rest start at default).
    """
    ranges = [float(v) for v in rotation_ranges]
    fixed = ranges[:-1] if fixed_start_ranges is None else [float(v) for v in fixed_start_ranges]
    stages = sds_shape(
        ReorientKnobs(rsi_probability=rsi_probability),
        PAPER,
        _promotion(threshold, window, min_frames, max_frames),
        random_phase_speeds=ranges,
        fixed_start_speeds=fixed,
    )
    stages[-1].criterion = Never()  # the final task trains to the run's frame budget
    return stages


def range_only(
    rotation_ranges: Sequence[float] = (PI / 16, PI / 8, 3 * PI / 16),
    threshold: float = 0.6,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 3_000_000,
) -> list[Stage]:
    """Ablation: growing goal-rotation ranges from the default start, no hold and no RSI."""
    stages = sds_shape(
        ReorientKnobs(),
        PAPER,
        _promotion(threshold, window, min_frames, max_frames),
        random_phase_speeds=[],
        fixed_start_speeds=[float(v) for v in rotation_ranges],
        include_hold=False,
    )
    stages[-1].criterion = Never()
    return stages


def none() -> list[Stage]:
    """No curriculum: the paper's task from the start."""
    return single_stage("final", PAPER)
