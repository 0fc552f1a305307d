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

from curriculum_rl import PromotionDefaults, Stage, single_stage, stages_from_entries
from curriculum_rl.curriculum.criteria import Never
from curriculum_rl_tasks.hand_pose.params import MYOSUITE, PAPER, HandPoseParams

METRIC = "eval/solved_fraction"
FINALS: dict[str, HandPoseParams] = {"myosuite": MYOSUITE, "paper": PAPER}
DISTANCES = (0.1, 0.2, 0.35, 0.5, 0.75)


def _final(final: str) -> HandPoseParams:
    if final not in FINALS:
        raise ValueError(f"final must be one of {sorted(FINALS)}, got {final!r}")
    return FINALS[final]


def _label(value: float) -> str:
    return f"{value:g}"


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
        threshold: promote when the mean eval solved fraction of ``window`` evaluations
            reaches this, after ``min_frames`` frames in the stage ...
        window: ... (evaluations averaged),
        min_frames: ... (frames every stage trains at least),
        max_frames: ... or when a stage has trained this many frames.
    """
    task = _final(final)
    steps = [float(d) for d in distances if float(d) < task.target_distance]
    if any(d < 0.0 for d in steps):
        raise ValueError(f"distances must be >= 0, got {list(distances)}")
    entries = [
        {
            "name": f"{k:02d}_distance_{_label(d)}",
            "params": {"target_distance": d},
            "description": f"targets {d:g} of the way from the start pose to a full-range draw",
        }
        for k, d in enumerate(steps, start=1)
    ]
    entries.append(
        {
            "name": f"{len(steps) + 1:02d}_final",
            "params": {"target_distance": task.target_distance},
            "description": f"the {final} task",
        }
    )
    promotion = PromotionDefaults(METRIC, threshold, window, int(min_frames), int(max_frames))
    return stages_from_entries(entries, task, promotion, final_criterion=Never())


def half_range() -> list[Stage]:
    """The paper's control task from the start, as the reference trained it (no curriculum)."""
    return single_stage("final", dataclasses.replace(PAPER))


def none(final: str = "myosuite") -> list[Stage]:
    """No curriculum: the final task (``myosuite`` or ``paper``) from the start."""
    return single_stage("final", _final(final))
