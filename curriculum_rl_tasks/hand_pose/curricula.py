"""Hand-pose curricula: ``target_distance`` (default, easier first), ``init_distance``,
``tolerance``, ``target_pool``, ``half_range`` and ``none``.

``target_distance`` grows the knob of the same name: each target joint angle lies the fraction
``d`` of the way from the episode's start pose to a full-range draw, so the first stages ask for
small corrections around wherever the hand starts and the last one is the final task.
``init_distance`` keeps the final task's targets and starts the hand part of the way to them
(the reference's SDS reset), further each stage.
``tolerance`` keeps the final task's targets and tightens ``pose_threshold`` (what counts as
solved, in the promotion and in the reward's ``solved`` term) down to the final task's own, so
the first stages pay for getting part of the way. ``target_pool`` keeps the final task and
draws its targets from a few fixed ones first (``target_pool`` 1, 8, 64), then fresh each
episode: a few poses to learn before the whole space of them. The reference trained the
paper's control task with ``target_distance`` fixed at 0.5 (targets in half of each range
around rest) and no curriculum, which ``half_range`` reproduces.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from curriculum_rl import Stage, single_stage, stages_from_entries
from curriculum_rl.curriculum.criteria import Never
from curriculum_rl_tasks.hand_pose.params import MYOSUITE, PAPER, HandPoseParams
from curriculum_rl_tasks.myohand.free_hand_curricula import knob_ladder, promotion

FINALS: dict[str, HandPoseParams] = {"myosuite": MYOSUITE, "paper": PAPER}
DISTANCES = (0.1, 0.2, 0.35, 0.5, 0.75)
# Pose thresholds (rad, 23-joint norm) before the control task's 0.8. Letting the hand go from
# rest solves 0.15 of the control task's steps at 1.5 and none at 1.25
# (bench/constant_actions.py).
TOLERANCES = (1.5, 1.25, 1.0)
POOLS = (1, 8, 64)
# Where the hand starts, as the fraction of the way back from the target to the start pose.
# Letting the hand go solves 0.17 of the control task's steps from 0.5 and none from 0.65.
INIT_DISTANCES = (0.5, 0.65, 0.8)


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


def init_distance(
    distances: Sequence[float] = INIT_DISTANCES,
    final: str = "paper",
    threshold: float = 0.5,
    window: int = 3,
    min_frames: int = 100_000,
    max_frames: int = 2_000_000,
) -> list[Stage]:
    """The final task's targets, the hand starting part of the way to them, then from the start.

    Args:
        distances: ``init_distance`` of the stages before the final one (the hand starts at
            ``(1 - d) target + d start``); values not below 1 are dropped.
        final: the task trained last: ``"paper"`` (the control task, the default) or
            ``"myosuite"``.
        threshold, window, min_frames, max_frames: the promotion rule
            (:func:`~curriculum_rl_tasks.myohand.free_hand_curricula.promotion`).
    """
    return knob_ladder(
        _final(final),
        "init_distance",
        distances,
        "distances",
        "start",
        "the final targets, the hand starting {:g} of the way back from them",
        f"the {final} task",
        promotion(threshold, window, min_frames, max_frames),
    )


def tolerance(
    thresholds: Sequence[float] = TOLERANCES,
    final: str = "paper",
    threshold: float = 0.5,
    window: int = 3,
    min_frames: int = 100_000,
    max_frames: int = 2_000_000,
) -> list[Stage]:
    """The final task's targets with a pose threshold that tightens to the final task's own.

    Args:
        thresholds: ``pose_threshold`` (rad) of the stages before the final one; values not
            above the final task's own are dropped.
        final: the task trained last: ``"paper"`` (the control task, the default) or
            ``"myosuite"``.
        threshold, window, min_frames, max_frames: the promotion rule
            (:func:`~curriculum_rl_tasks.myohand.free_hand_curricula.promotion`), on the solved
            fraction at the stage's own pose threshold.
    """
    return knob_ladder(
        _final(final),
        "pose_threshold",
        thresholds,
        "thresholds",
        "tolerance",
        "the final targets, solved below {:g} rad",
        f"the {final} task",
        promotion(threshold, window, min_frames, max_frames),
        easier="above",
    )


def target_pool(
    pools: Sequence[int] = POOLS,
    final: str = "paper",
    threshold: float = 0.5,
    window: int = 3,
    min_frames: int = 100_000,
    max_frames: int = 2_000_000,
) -> list[Stage]:
    """The final task with its targets drawn from a fixed pool that grows, then fresh draws.

    Args:
        pools: ``target_pool`` of the stages before the final one (each >= 1, rising; the
            pools are nested, so each stage adds targets to the last one's).
        final: the task trained last: ``"paper"`` (the control task, the default) or
            ``"myosuite"``.
        threshold, window, min_frames, max_frames: the promotion rule
            (:func:`~curriculum_rl_tasks.myohand.free_hand_curricula.promotion`).
    """
    sizes = [int(k) for k in pools]
    if any(k < 1 for k in sizes) or sizes != sorted(set(sizes)):
        raise ValueError(f"pools must be rising sizes >= 1, got {list(pools)}")
    entries = [
        {
            "name": f"{n:02d}_pool_{k}",
            "params": {"target_pool": k},
            "description": f"the {final} task's targets, one of {k} fixed ones",
        }
        for n, k in enumerate(sizes, start=1)
    ]
    entries.append(
        {
            "name": f"{len(sizes) + 1:02d}_final",
            "params": {"target_pool": 0},
            "description": f"the {final} task (a fresh target each episode)",
        }
    )
    rule = promotion(threshold, window, min_frames, max_frames)
    return stages_from_entries(entries, _final(final), rule, final_criterion=Never())


def half_range() -> list[Stage]:
    """The paper's control task from the start, as the reference trained it (no curriculum)."""
    return single_stage("final", dataclasses.replace(PAPER))


def none(final: str = "myosuite") -> list[Stage]:
    """No curriculum: the final task (``myosuite`` or ``paper``) from the start."""
    return single_stage("final", _final(final))
