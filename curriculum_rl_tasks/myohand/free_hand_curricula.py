"""The curriculum shape the object-free MyoHand tasks (``hand_pose``, ``hand_reach``) share.

Both grow one knob of their params -- ``target_distance`` of the pose targets, ``target_region``
of the reach targets -- through a ladder of values up to the final task's own, so the first
stages ask for small movements near where the hand starts (:func:`knob_ladder`; a ladder can
also fall to the final value, as hand_pose's ``tolerance`` of ``pose_threshold``). Each stage
promotes when the mean of ``window`` evaluations of the solved fraction reaches ``threshold``
after ``min_frames``, or after ``max_frames``; the final task trains to the run's frame budget.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from curriculum_rl import PromotionDefaults, Stage, stages_from_entries
from curriculum_rl.curriculum.criteria import Never

METRIC = "eval/solved_fraction"


def knob_ladder(
    final: Any,
    knob: str,
    values: Sequence[float],
    values_name: str,
    label: str,
    describe: str,
    final_description: str,
    promotion: PromotionDefaults,
    easier: str = "below",
) -> list[Stage]:
    """Stages with ``knob`` at each of ``values`` easier than the ``final`` task's own, then
    ``final``.

    Args:
        final: the final task's params (every stage starts from them).
        knob: the params field the ladder grows.
        values: its values before the final stage; those not easier than the final task's are
            dropped, and all must be >= 0 (the error names them ``values_name``).
        values_name: the name of ``values`` as the curriculum's parameter.
        label: the stage names' word: ``01_<label>_<value>``, ..., then ``<k>_final``.
        describe: the stage description, ``describe.format(value)``.
        final_description: the final stage's description.
        promotion: the promotion rule of every stage but the last (see :func:`promotion`).
        easier: ``"below"`` when smaller values of ``knob`` make the task easier (a distance:
            the ladder rises to the final value), ``"above"`` when larger ones do (a
            tolerance: the ladder falls to it).
    """
    if easier not in ("below", "above"):
        raise ValueError(f"easier must be 'below' or 'above', got {easier!r}")
    last = getattr(final, knob)
    sign = 1.0 if easier == "below" else -1.0
    steps = [float(v) for v in values if sign * float(v) < sign * last]
    if any(float(v) < 0.0 for v in values):
        raise ValueError(f"{values_name} must be >= 0, got {list(values)}")
    entries = [
        {"name": f"{k:02d}_{label}_{v:g}", "params": {knob: v}, "description": describe.format(v)}
        for k, v in enumerate(steps, start=1)
    ]
    entries.append(
        {
            "name": f"{len(steps) + 1:02d}_final",
            "params": {knob: last},
            "description": final_description,
        }
    )
    return stages_from_entries(entries, final, promotion, final_criterion=Never())


def promotion(threshold: float, window: int, min_frames: int, max_frames: int) -> PromotionDefaults:
    """Promote when the mean eval solved fraction of ``window`` evaluations reaches
    ``threshold`` after ``min_frames`` frames in the stage, or after ``max_frames``."""
    return PromotionDefaults(METRIC, threshold, window, int(min_frames), int(max_frames))
