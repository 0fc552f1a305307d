"""Pen-twirl curricula: SDS (the default), a rotation-range-only ablation, and none.

The SDS words mean what :mod:`curriculum_rl_tasks.object_curricula` says for an object turned to
a goal; here the "trajectory" is the rotation from the pen's default start (lying across the
palm) to the goal orientation, so the hold starts the pen at goal orientations, i.e.
intermediate orientations between lying and upright. The goal range ``goal_rot = (-v, v)`` (rad)
applies to the x and y Euler angles. Target and physics randomisation: none (the pen task
randomises neither; both knobs are identities, so stages that would use them are left out).

``sds`` with its defaults: hold at goals within +-1 rad (the paper's range), then goals within
+-0.5 and +-1 from random phases, then +-0.5 from the default start, then the paper's task
(+-1 from the default start). Each stage promotes when the mean of ``window`` evaluations of the
solved fraction reaches ``threshold`` after ``min_frames``, or after ``max_frames``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from curriculum_rl import Stage, single_stage
from curriculum_rl_tasks import object_curricula
from curriculum_rl_tasks.object_curricula import METRIC as METRIC
from curriculum_rl_tasks.object_curricula import ObjectKnobs
from curriculum_rl_tasks.pen.params import PAPER, PenParams

# The rotation ranges (rad) the default SDS trains before the paper's +-1.
SDS_RANGES = (0.5, 1.0)


@dataclasses.dataclass(frozen=True)
class PenKnobs(ObjectKnobs):
    """The pen task's meaning of the SDS words (see the module docstring).

    Attributes:
        rsi_probability: P(RSI start) in the random-phase stages.
        target: the final task (its weights are replaced by those of the stage before it).
    """

    target: PenParams = PAPER


def sds(
    rotation_ranges: Sequence[float] = SDS_RANGES,
    fixed_start_ranges: Sequence[float] | None = None,
    threshold: float = 0.6,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 3_000_000,
    rsi_probability: float = 1.0,
) -> list[Stage]:
    """Static-to-dynamic stabilisation for the pen (arguments: :func:`object_curricula.sds`;
    ``rsi_probability``: P(RSI start) in the random-phase stages, the rest start at default)."""
    knobs = PenKnobs(rsi_probability=rsi_probability)
    return object_curricula.sds(
        knobs, rotation_ranges, fixed_start_ranges, threshold, window, min_frames, max_frames
    )


def range_only(
    rotation_ranges: Sequence[float] = (0.25, 0.5, 0.75),
    threshold: float = 0.6,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 3_000_000,
) -> list[Stage]:
    """Ablation: growing goal-rotation ranges from the default start, no hold and no RSI."""
    return object_curricula.range_only(
        PenKnobs(), rotation_ranges, threshold, window, min_frames, max_frames
    )


def none() -> list[Stage]:
    """No curriculum: the paper's task from the start."""
    return single_stage("final", PAPER)
