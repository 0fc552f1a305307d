"""Die-reorientation curricula: SDS (the default), a rotation-range-only ablation, and none.

The SDS words mean what :mod:`curriculum_rl_tasks.myohand.object_curricula` says for an object
turned to a goal; here the "trajectory" is the rotation from the die's default start to the goal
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
from typing import Any

from curriculum_rl_tasks.myohand import object_curricula
from curriculum_rl_tasks.myohand.object_curricula import ObjectKnobs
from curriculum_rl_tasks.reorient.params import (
    MYOSUITE_P2,
    NOMINAL_MASS,
    PAPER,
    ReorientParams,
)

PI = math.pi
# The rotation ranges (rad) the default SDS trains before the paper's +-pi/4.
SDS_RANGES = (PI / 8, PI / 4)
# The rotation ranges (rad) of the range-only ablation before the paper's task.
RANGE_ONLY_RANGES = (PI / 16, PI / 8, 3 * PI / 16)


@dataclasses.dataclass(frozen=True)
class ReorientKnobs(ObjectKnobs):
    """The die task's meaning of the SDS words (see the module docstring): the attributes
    of :class:`ObjectKnobs`, with the paper's Reorient task as the final ``target``."""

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


# The plugin's curricula (curriculum=sds|range_only|none).
sds, range_only, none = object_curricula.task_curricula(
    ReorientKnobs, SDS_RANGES, RANGE_ONLY_RANGES
)
