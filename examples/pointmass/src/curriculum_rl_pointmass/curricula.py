"""The point mass's curricula: the target moves farther away stage by stage."""

from __future__ import annotations

from collections.abc import Sequence

from curriculum_rl import PromotionDefaults, Stage, single_stage, stages_from_entries
from curriculum_rl_pointmass.env import PointMassParams


def distance(
    distances: Sequence[float] = (0.25, 0.5, 1.0),
    threshold: float = 0.6,
    final_threshold: float = 0.55,
    window: int = 2,
    min_frames: int = 0,
    max_frames: int | None = None,
    distance_weight: float = 1.0,
) -> list[Stage]:
    """One stage per target distance; promote on the eval solved fraction.

    Args:
        distances: target distance of each stage (m); the last is the task itself.
        threshold: solved fraction (mean of ``window`` evaluations) that promotes a stage.
        final_threshold: the same for the last stage (farther targets leave fewer steps to hold).
        window: evaluations averaged.
        min_frames: frames a stage trains before it can be promoted.
        max_frames: frame budget after which a stage is promoted anyway (``None``: no limit).
        distance_weight: weight of the dense distance reward in every stage (0: sparse).
    """
    promotion = PromotionDefaults("eval/solved_fraction", threshold, window, min_frames, max_frames)
    entries = [
        {
            "name": f"distance_{d:g}",
            "params": {"target_distance": float(d), "distance_weight": float(distance_weight)},
            **({"promote": {"threshold": final_threshold}} if i == len(distances) - 1 else {}),
        }
        for i, d in enumerate(distances)
    ]
    return stages_from_entries(entries, PointMassParams(), promotion)


def budget(
    distances: Sequence[float] = (0.25, 0.5, 1.0), frames_per_stage: int = 16_000
) -> list[Stage]:
    """A fixed schedule: each distance for ``frames_per_stage`` frames, whatever the policy does.

    Frame-budget promotion makes the stage sequence deterministic in frames, which is what
    resume tests and time-boxed comparisons need.
    """
    entries = [
        {
            "name": f"distance_{d:g}",
            "params": {"target_distance": float(d)},
            "promote": {"frame_budget": {"frames": int(frames_per_stage)}},
        }
        for d in distances
    ]
    return stages_from_entries(entries, PointMassParams(), PromotionDefaults())


def none(distance: float = 1.0, distance_weight: float = 1.0) -> list[Stage]:
    """No curriculum: the far target from the start.

    Args:
        distance: the target distance (m).
        distance_weight: weight of the dense distance reward (0: sparse), as in ``distance``.
    """
    return single_stage(
        "final", PointMassParams(target_distance=distance, distance_weight=distance_weight)
    )
