"""Die-reorientation curricula: SDS (the default), a rotation-range-only ablation, and none.

The SDS words mean what :mod:`curriculum_rl_tasks.object_curricula` says for an object turned to
a goal; here the "trajectory" is the rotation from the die's default start to the goal
orientation (all three Euler angles in ``goal_rot = (-v, v)``, rad), and :class:`ReorientKnobs`
adds the two randomisations:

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

from curriculum_rl import Stage, single_stage
from curriculum_rl_tasks import object_curricula
from curriculum_rl_tasks.object_curricula import METRIC as METRIC
from curriculum_rl_tasks.object_curricula import ObjectKnobs
from curriculum_rl_tasks.reorient.params import (
    MYOSUITE_P2,
    NOMINAL_MASS,
    PAPER,
    ReorientParams,
)

PI = math.pi
# The rotation ranges (rad) the default SDS trains before the paper's +-pi/4.
SDS_RANGES = (PI / 8, PI / 4)


@dataclasses.dataclass(frozen=True)
class ReorientKnobs(ObjectKnobs):
    """The die task's meaning of the SDS words (see the module docstring).

    Attributes:
        rsi_probability: P(RSI start) in the random-phase stages.
        target: the final task (its weights are replaced by those of the stage before it).
    """

    target: ReorientParams = PAPER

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


def sds(
    rotation_ranges: Sequence[float] = SDS_RANGES,
    fixed_start_ranges: Sequence[float] | None = None,
    threshold: float = 0.6,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 3_000_000,
    rsi_probability: float = 1.0,
) -> list[Stage]:
    """Static-to-dynamic stabilisation for the die (arguments: :func:`object_curricula.sds`;
    ``rsi_probability``: P(RSI start) in the random-phase stages, the rest start at default)."""
    knobs = ReorientKnobs(rsi_probability=rsi_probability)
    return object_curricula.sds(
        knobs, rotation_ranges, fixed_start_ranges, threshold, window, min_frames, max_frames
    )


def range_only(
    rotation_ranges: Sequence[float] = (PI / 16, PI / 8, 3 * PI / 16),
    threshold: float = 0.6,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 3_000_000,
) -> list[Stage]:
    """Ablation: growing goal-rotation ranges from the default start, no hold and no RSI."""
    return object_curricula.range_only(
        ReorientKnobs(), rotation_ranges, threshold, window, min_frames, max_frames
    )


def none() -> list[Stage]:
    """No curriculum: the paper's task from the start."""
    return single_stage("final", PAPER)
