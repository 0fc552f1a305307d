"""Pen-twirl curricula: SDS (the default), a rotation-range-only ablation, and none.

The generic SDS shape lives in the core (:func:`curriculum_rl.sds_shape`); :class:`PenKnobs` says
what its words mean here. The "trajectory" is the rotation from the pen's default start (lying
across the palm) to the goal orientation:

* phase -- where along that rotation the pen starts: random phases are RSI starts a U(0, 1)
  fraction of the way from the goal back to the default pose; the fixed start is the default
  pose (the task itself);
* hold -- start on the goal (RSI distance 0) and keep it there: the pen starts at goal
  orientations, i.e. intermediate orientations between lying and upright;
* speed -- how far the goal turns: the Euler-angle range ``goal_rot = (-v, v)`` (rad) of x and y;
* target and physics randomisation -- none (the pen task randomises neither; both knobs are
  identities, so stages that would use them are left out).

``sds`` with its defaults: hold at goals within +-1 rad (the paper's range), then goals within
+-0.5 and +-1 from random phases, then +-0.5 from the default start, then the paper's task
(+-1 from the default start). Each stage promotes when the mean of ``window`` evaluations of the
solved fraction reaches ``threshold`` after ``min_frames``, or after ``max_frames``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from curriculum_rl import PromotionDefaults, Stage, sds_shape, single_stage
from curriculum_rl.curriculum.criteria import Never
from curriculum_rl_tasks.pen.params import PAPER, PenParams

METRIC = "eval/solved_fraction"
# The rotation ranges (rad) the default SDS trains before the paper's +-1.
SDS_RANGES = (0.5, 1.0)


@dataclasses.dataclass(frozen=True)
class PenKnobs:
    """The pen task's meaning of the SDS words (see the module docstring).

    Attributes:
        rsi_probability: P(RSI start) in the random-phase stages.
        target: the final task (its weights are replaced by those of the stage before it).
    """

    rsi_probability: float = 1.0
    target: PenParams = PAPER

    def hold(self, p: PenParams) -> PenParams:
        return dataclasses.replace(p, rsi_distance=(0.0, 0.0))

    def speed(self, p: PenParams, value: Any) -> PenParams:
        v = float(value)
        return dataclasses.replace(p, goal_rot=(-v, v))

    def random_phase(self, p: PenParams, enabled: bool) -> PenParams:
        if not enabled:
            return dataclasses.replace(p, rsi_probability=0.0)
        return dataclasses.replace(p, rsi_probability=self.rsi_probability, rsi_distance=(0.0, 1.0))

    def randomise_targets(self, p: PenParams, level: Any) -> PenParams:
        del level  # the pen's goal position is its start position
        return p

    def randomise_physics(self, p: PenParams, level: Any) -> PenParams:
        del level  # no physics randomisation in the pen task
        return p

    def final(self, p: PenParams) -> PenParams:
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
    """Static-to-dynamic stabilisation for the pen.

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
        PenKnobs(rsi_probability=rsi_probability),
        PAPER,
        _promotion(threshold, window, min_frames, max_frames),
        random_phase_speeds=ranges,
        fixed_start_speeds=fixed,
    )
    stages[-1].criterion = Never()  # the final task trains to the run's frame budget
    return stages


def range_only(
    rotation_ranges: Sequence[float] = (0.25, 0.5, 0.75),
    threshold: float = 0.6,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 3_000_000,
) -> list[Stage]:
    """Ablation: growing goal-rotation ranges from the default start, no hold and no RSI."""
    stages = sds_shape(
        PenKnobs(),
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
