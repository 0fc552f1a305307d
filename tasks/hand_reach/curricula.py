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

from curriculum_rl import PromotionDefaults, Stage, single_stage, stages_from_entries
from curriculum_rl.curriculum.criteria import Never
from curriculum_rl_tasks.hand_reach.params import MYOSUITE

METRIC = "eval/solved_fraction"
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
        threshold: promote when the mean eval solved fraction of ``window`` evaluations
            reaches this, after ``min_frames`` frames in the stage ...
        window: ... (evaluations averaged),
        min_frames: ... (frames every stage trains at least),
        max_frames: ... or when a stage has trained this many frames.
    """
    steps = [float(r) for r in regions if float(r) < 1.0]
    if any(r < 0.0 for r in steps):
        raise ValueError(f"regions must be >= 0, got {list(regions)}")
    entries = [
        {
            "name": f"{k:02d}_region_{r:g}",
            "params": {"target_region": r},
            "description": f"targets {r:g} of the way from the start tips into the boxes",
        }
        for k, r in enumerate(steps, start=1)
    ]
    entries.append(
        {"name": f"{len(steps) + 1:02d}_final", "params": {"target_region": 1.0},
         "description": "the MyoSuite task"}
    )  # fmt: skip
    promotion = PromotionDefaults(METRIC, threshold, window, int(min_frames), int(max_frames))
    return stages_from_entries(entries, MYOSUITE, promotion, final_criterion=Never())


def none() -> list[Stage]:
    """No curriculum: MyoSuite's task from the start."""
    return single_stage("final", MYOSUITE)
