"""Hand-reach curricula: ``target_region`` (the default, easier first) and ``none``.

``target_region`` grows the knob of the same name: each fingertip's target lies the fraction
``r`` of the way from the tip's start position to a draw from MyoSuite's box, so the target
region is a shrunken copy of the boxes pulled towards the open hand's tips. The first stages
ask for small finger movements; the last one is the final task (``r = 1``). (Growing the boxes
around their own centres instead would not make the task easier: the centres lie 0.2 m from the
start tips, far outside the solved radius of 0.0625 m.)
"""

from __future__ import annotations

from collections.abc import Sequence

from curriculum_rl import Stage, single_stage
from curriculum_rl_tasks.hand_reach.params import MYOSUITE
from curriculum_rl_tasks.myohand.free_hand_curricula import knob_ladder, promotion

REGIONS = (0.1, 0.25, 0.4, 0.55, 0.7, 0.85)


def target_region(
    regions: Sequence[float] = REGIONS,
    threshold: float = 0.5,
    window: int = 3,
    min_frames: int = 200_000,
    max_frames: int = 5_000_000,
) -> list[Stage]:
    """The target region grows from the start tips to MyoSuite's boxes, then the final task.

    Args:
        regions: ``target_region`` of the stages before the final one (values >= 1 dropped).
        threshold, window, min_frames, max_frames: the promotion rule
            (:func:`~curriculum_rl_tasks.myohand.free_hand_curricula.promotion`).
    """
    return knob_ladder(
        MYOSUITE,
        "target_region",
        regions,
        "regions",
        "region",
        "targets {:g} of the way from the start tips into the boxes",
        "the MyoSuite task",
        promotion(threshold, window, min_frames, max_frames),
    )


def none() -> list[Stage]:
    """No curriculum: MyoSuite's task from the start."""
    return single_stage("final", MYOSUITE)
