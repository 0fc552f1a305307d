"""Pen-twirl curricula: SDS (the default), a rotation-range-only ablation, a goal-distance
ladder, and none.

The SDS words mean what :mod:`curriculum_rl_tasks.myohand.object_curricula` says for an object
turned to a goal; here the "trajectory" is the rotation from the pen's default start (lying across
the palm) to the goal orientation, so the hold starts the pen at goal orientations, i.e.
intermediate orientations between lying and upright. The goal range ``goal_rot = (-v, v)`` (rad)
applies to the x and y Euler angles. Target and physics randomisation: none (the pen task
randomises neither; both knobs are identities, so stages that would use them are left out).

``sds`` with its defaults: hold at goals within +-1 rad (the paper's range), then goals within
+-0.5 and +-1 from random phases, then +-0.5 from the default start, then the paper's task
(+-1 from the default start). Each stage promotes when the mean of ``window`` evaluations of the
solved fraction reaches ``threshold`` after ``min_frames``, or after ``max_frames``.

``goal_distance`` keeps the pen's start and turns the goal instead: each stage's goal lies the
fraction ``d`` of the way from the pen's default orientation to a draw of the paper's goals, so
the first stage (``d = 0``) is a static hold of the pen as it lies and the later ones ask for
growing turns from there. SDS's hold starts the pen at goal orientations, most of them near
upright and so lifted clear of the palm, where no hand keeps it: that stage scored the
final task's level and taught nothing (see the README's ablation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from curriculum_rl import Stage
from curriculum_rl_tasks.myohand import object_curricula
from curriculum_rl_tasks.myohand.free_hand_curricula import knob_ladder
from curriculum_rl_tasks.myohand.object_curricula import ObjectKnobs, promotion
from curriculum_rl_tasks.pen.params import PAPER, PenParams

# The rotation ranges (rad) the default SDS trains before the paper's +-1.
SDS_RANGES = (0.5, 1.0)
# The rotation ranges (rad) of the range-only ablation before the paper's task.
RANGE_ONLY_RANGES = (0.25, 0.5, 0.75)
# The goal distances the goal-distance ladder trains before the paper's task (d = 1).
GOAL_DISTANCES = (0.0, 0.25, 0.5, 0.75)


@dataclasses.dataclass(frozen=True)
class PenKnobs(ObjectKnobs):
    """The pen task's meaning of the SDS words (see the module docstring): the attributes
    of :class:`ObjectKnobs`, with the paper's Pen task as the final ``target``."""

    target: PenParams = PAPER


# The plugin's curricula (curriculum=sds|range_only|none).
sds, range_only, none = object_curricula.task_curricula(PenKnobs, SDS_RANGES, RANGE_ONLY_RANGES)


def goal_distance(
    distances: Sequence[float] = GOAL_DISTANCES,
    threshold: float = 0.6,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 3_000_000,
) -> list[Stage]:
    """Hold the pen as it lies, then goals growing from its default orientation to the paper's.

    Args:
        distances: ``goal_distance`` of the stages before the paper's task (``d = 1``); values
            not below 1 are dropped.
        threshold, window, min_frames, max_frames: the promotion rule of every stage but the
            last (:func:`~curriculum_rl_tasks.myohand.object_curricula.promotion`).
    """
    return knob_ladder(
        PAPER,
        "goal_distance",
        distances,
        "distances",
        "goal",
        "goals {:g} of the way from the pen's default orientation to the paper's",
        "the paper's task",
        promotion(threshold, window, min_frames, max_frames),
    )
