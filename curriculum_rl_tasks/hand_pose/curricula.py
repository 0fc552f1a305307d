"""Hand-pose curricula: ``target_distance`` (default, easier first), ``half_range`` and ``none``.

``target_distance`` grows the knob of the same name: each target joint angle lies the fraction
``d`` of the way from the episode's start pose to a full-range draw, so the first stages ask for
small corrections around wherever the hand starts and the last one is the final task. The
reference trained the paper's control task with this knob fixed at 0.5 (targets in half of each
range around rest) and no curriculum, which ``half_range`` reproduces.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from curriculum_rl import Stage, single_stage
from curriculum_rl_tasks.hand_pose.params import MYOSUITE, PAPER, HandPoseParams
from curriculum_rl_tasks.myohand.free_hand_curricula import knob_ladder, promotion

FINALS: dict[str, HandPoseParams] = {"myosuite": MYOSUITE, "paper": PAPER}
DISTANCES = (0.1, 0.2, 0.35, 0.5, 0.75)


def _final(final: str) -> HandPoseParams:
    if final not in FINALS:
        raise ValueError(f"final must be one of {sorted(FINALS)}, got {final!r}")
    return FINALS[final]


def target_distance(
    distances: Sequence[float] = DISTANCES,
    final: str = "myosuite",
    threshold: float = 0.5,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 5_000_000,
) -> list[Stage]:
    """Target distance grows from near the start pose to the full range, then the final task.

    Args:
        distances: ``target_distance`` of the stages before the final one; values not below
            the final task's own distance are dropped.
        final: the task trained last: ``"myosuite"`` (full range, random start) or ``"paper"``
            (half range around rest).
        threshold, window, min_frames, max_frames: the promotion rule
            (:func:`~curriculum_rl_tasks.myohand.free_hand_curricula.promotion`).
    """
    return knob_ladder(
        _final(final),
        "target_distance",
        distances,
        "distances",
        "distance",
        "targets {:g} of the way from the start pose to a full-range draw",
        f"the {final} task",
        promotion(threshold, window, min_frames, max_frames),
    )


def half_range() -> list[Stage]:
    """The paper's control task from the start, as the reference trained it (no curriculum)."""
    return single_stage("final", dataclasses.replace(PAPER))


def none(final: str = "myosuite") -> list[Stage]:
    """No curriculum: the final task (``myosuite`` or ``paper``) from the start."""
    return single_stage("final", _final(final))
