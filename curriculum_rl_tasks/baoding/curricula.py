"""Baoding curricula: SDS (the reference lineage by default) and the Figure 1G ablations.

The generic SDS shape lives in the core (:func:`curriculum_rl.sds_shape`); :class:`BaodingKnobs`
says what its words mean here:

* phase — the target trajectory's angle: a random phase (RSI) puts the balls on the targets
  somewhere along the ellipse; the fixed start is the task's 3π/4;
* speed — the target period in seconds (a float, or a ``(min, max)`` range);
* target randomisation — the start-angle offset allowed between targets and balls (radians;
  ``None`` = any angle, as in Phase II);
* physics randomisation — the fraction of Phase II's ball mass, size and friction ranges and of
  its ellipse radii (1.0 = Table 1's Phase II).

``sds`` with its defaults reproduces the 32 hand-run steps of the winning lineage
(``../shared/reference/sds-reference.md`` §1b), including the late PPO setting changes, with
automatic promotion: each stage promotes when the mean eval solved fraction of ``window``
evaluations reaches its threshold, after ``min_frames`` (or half the frames the reference ran
the step, if fewer), or when it has spent as many frames as the reference ran that step
(``max_frames_scale`` × its frames).

Thresholds: ``threshold_scale`` × the best score the reference recorded for the step
(:data:`REFERENCE_STEPS`), rounded down to 0.05. Those scores are the best ``eval/score`` / 1000
of the step's TensorBoard log, except step 01, whose log has no ``eval/score``: its score is the
peak of its deterministic evaluations (``evaluations.npz``, 75 episodes every 480k frames;
solved fraction inferred as (return - length) / 1000), 0.79 at 9.1M of its 10M frames (it passed
0.5 first at 4.3M), so with the default scale its threshold is 0.70; with ``min_frames`` 1M
(= min(1M, 0.5 × 10M)) the threshold, not the minimum, is what holds the stage. Step 30 has no
recorded score (no TensorBoard events in the reference's snapshot) and reuses step 29's.

Drop thresholds (F3 of the fidelity audit): 1.25 m, the custom envs' default and the official
Phase II task's, in steps 01 and 15-32; 1.3 m only in steps 02-14, whose configs set it.

Minibatches of the late steps (F6): sb3-contrib's recurrent buffer makes each minibatch of size
B from B consecutive steps of one env, so the LSTM is unrolled through whole episodes. The
stages that set ``minibatch_size`` 1024 or 4096 with 4096 steps per env set
``sequence_length`` to the minibatch size (1024 in steps 24-25, 4096 in 26-29 and 31-32), and
step 30 (128 steps per env, minibatches of 2048 = 16 envs × 128 steps) to 128; episodes
starting inside a sequence restart the LSTM there, as in sb3-contrib.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from curriculum_rl import PromotionDefaults, Stage, sds_shape, single_stage
from curriculum_rl.curriculum.criteria import Never
from curriculum_rl_tasks.baoding.params import (
    NOMINAL_BALL_MASS,
    NOMINAL_BALL_RADIUS,
    PHASE_1,
    PHASE_2,
    STATIC,
    BaodingParams,
)

PI = math.pi
METRIC = "eval/solved_fraction"

# The reference lineage, step by step: (frames it ran, best eval score it recorded or None).
# Step 01: the peak of its deterministic evaluations (no eval/score in its log); step 30: none.
REFERENCE_STEPS: tuple[tuple[float, float | None], ...] = (
    (10.0e6, 0.79),
    (4.50e6, 0.91),
    (4.93e6, 0.92),
    (5.92e6, 0.93),
    (10.0e6, 0.92),
    (4.78e6, 0.99),
    (1.73e6, 0.97),
    (10.0e6, 1.00),
    (10.0e6, 0.99),
    (4.27e6, 1.00),
    (6.45e6, 1.00),
    (6.74e6, 0.99),
    (8.04e6, 0.98),
    (7.48e6, 0.98),
    (7.36e6, 0.99),
    (5.55e6, 0.98),
    (2.17e6, 1.00),
    (5.38e6, 0.96),
    (3.05e6, 0.94),
    (10.0e6, 0.96),
    (3.79e6, 0.91),
    (8.24e6, 0.67),
    (5.00e6, 0.55),
    (1.31e6, 0.52),
    (1.11e6, 0.50),
    (8.88e6, 0.46),
    (30.0e6, 0.65),
    (5.18e6, 0.62),
    (0.98e6, 0.70),
    (32.3e6, None),
    (50.0e6, 0.72),
    (19.1e6, 0.73),
)
NARROW_RADII = {"x_radius": (0.023, 0.027), "y_radius": (0.025, 0.030)}
NOMINAL_RADII = {"x_radius": (0.025, 0.025), "y_radius": (0.028, 0.028)}


def _lerp(nominal: float, full: tuple[float, float], level: float) -> tuple[float, float]:
    return (nominal + level * (full[0] - nominal), nominal + level * (full[1] - nominal))


@dataclasses.dataclass(frozen=True)
class BaodingKnobs:
    """Baoding's meaning of the SDS words, for Phase I (CCW only) or Phase II (all tasks)."""

    phase: int = 2
    rsi_probability: float = 0.9

    def hold(self, p: BaodingParams) -> BaodingParams:
        return dataclasses.replace(p, period=STATIC)

    def speed(self, p: BaodingParams, value: Any) -> BaodingParams:
        task = "random" if self.phase == 2 else "ccw"
        return dataclasses.replace(p, period=_period(value), task=task)

    def random_phase(self, p: BaodingParams, enabled: bool) -> BaodingParams:
        return dataclasses.replace(p, rsi_probability=self.rsi_probability if enabled else 0.0)

    def randomise_targets(self, p: BaodingParams, level: float | None) -> BaodingParams:
        # Phase II's randomisation stages run the P2 task's drop threshold (1.25; F3), in the
        # lineage and in the ablations alike.
        drop = PHASE_2.drop_threshold if self.phase == 2 else p.drop_threshold
        return dataclasses.replace(
            p,
            rsi_probability=0.0,
            overlap_probability=0.0,
            init_angle_limit=level,
            drop_threshold=drop,
        )

    def randomise_physics(self, p: BaodingParams, level: float) -> BaodingParams:
        level = float(level)
        delta = tuple(level * d for d in PHASE_2.ball_friction_delta)
        return dataclasses.replace(
            p,
            ball_mass=_lerp(NOMINAL_BALL_MASS, PHASE_2.ball_mass, level),
            ball_radius=_lerp(NOMINAL_BALL_RADIUS, PHASE_2.ball_radius, level),
            ball_friction_delta=delta,
            x_radius=_lerp(0.025, PHASE_2.x_radius, level),
            y_radius=_lerp(0.028, PHASE_2.y_radius, level),
        )

    def final(self, p: BaodingParams) -> BaodingParams:
        target = PHASE_2 if self.phase == 2 else PHASE_1
        keep = (
            "finger_noise",
            *(f.name for f in dataclasses.fields(p) if f.name.startswith("weight_")),
        )
        return dataclasses.replace(target, **{k: getattr(p, k) for k in keep})


def _period(value: Any) -> float | tuple[float, float]:
    if isinstance(value, (tuple, list)):
        return (float(value[0]), float(value[1]))
    return float(value)


def _promotion(window: int, min_frames: int) -> PromotionDefaults:
    return PromotionDefaults(METRIC, 0.9, window=window, min_frames=int(min_frames))


def _threshold(score: float, scale: float) -> float:
    return round(math.floor(scale * score / 0.05 + 1e-9) * 0.05, 2)


def reference_scores() -> list[tuple[float, float]]:
    """:data:`REFERENCE_STEPS` with each missing score replaced by the previous step's (step 30
    takes step 29's)."""
    out: list[tuple[float, float]] = []
    for frames, score in REFERENCE_STEPS:
        out.append((frames, score if score is not None else out[-1][1]))
    return out


# Steps 01-26 of the lineage in the SDS shape; steps 27-32 refine the final task.
_LINEAGE_SHAPE: dict[str, Any] = {
    "random_phase_speeds": [30, 25, 20, 15],  # steps 02-05
    "fixed_start_speeds": [10, 9, 8, 7, 7, 6, 5, (4.5, 5.0), (4.5, 5.5)],  # steps 06-14
    "target_levels": [None, 0.05 * PI, 0.1 * PI, 0.33 * PI, 0.5 * PI, 0.6 * PI, 0.8 * PI],  # 15-21
    "physics_levels": [1.0, 1.0, 1.0, 1.0],  # steps 22-25
}
_LINEAGE_ADJUST: dict[int, dict[str, Any]] = {
    1: {"params": {"rsi_probability": 1.0, "drop_threshold": 1.25}},
    2: {"params": {"rsi_probability": 0.95, "drop_threshold": 1.3}},  # steps 02-14 only
    10: {"description": "period 7 again (the reference resumed step 09)"},
    14: {"params": NARROW_RADII},
    15: {
        "params": {"overlap_probability": 0.9, "drop_threshold": 1.25},  # the P2 env's default
        "description": "targets on the balls w.p. 0.9",
    },
    17: {"params": {"period": 25.0, **NOMINAL_RADII}},
    18: {"params": {"period": 20.0, **NARROW_RADII}},
    22: {"params": {"init_angle_limit": 0.6 * PI}, "algo": {"clip_epsilon": 0.2}},
    23: {"params": {"period": 8.0, "finger_noise": 0.2}},
    24: {
        "params": {"period": (7.0, 8.0), "finger_noise": 0.1},
        "algo": {"steps_per_env": 4096, "minibatch_size": 1024, "sequence_length": 1024},
    },
    25: {"algo": {"entropy_coeff": 0.01}},
    26: {
        "params": {"finger_noise": 0.1, "drop_threshold": 1.25},  # explicit, whatever PHASE_2 says
        "algo": {
            "lr": 2.5e-4,
            "minibatch_size": 4096,
            "sequence_length": 4096,
            "entropy_coeff": 2.5e-4,
        },
    },
}
_LINEAGE_AFTER_FINAL: list[dict[str, Any]] = [
    {"name": "final_lr5e-5", "params": {"finger_noise": 0.0}, "algo": {"lr": 5e-5}},
    {
        "name": "final_offset_pi_pos10",
        "params": {
            "init_angle_limit": PI,
            "weight_pos_dist_1": 10.0,
            "weight_pos_dist_2": 10.0,
            **NARROW_RADII,
        },
    },
    {"name": "final_pos10", "params": {"x_radius": (0.020, 0.030), "y_radius": (0.022, 0.032)}},
    {
        "name": "final_pos10_small_batch",
        "algo": {
            "lr": 2e-5,
            "steps_per_env": 128,
            "minibatch_size": 2048,
            "sequence_length": 128,
            "entropy_coeff": 2.5e-5,
        },
    },
    {
        "name": "final_pos5",
        "params": {"weight_pos_dist_1": 5.0, "weight_pos_dist_2": 5.0},
        "algo": {
            "lr": 5e-5,
            "clip_epsilon": 0.3,
            "steps_per_env": 4096,
            "minibatch_size": 4096,
            "sequence_length": 4096,
            "entropy_coeff": 2.5e-4,
            "critic_coeff": 1.0,
        },
    },
    {"name": "final_pos5_continued", "description": "the reference resumed step 31"},
]


def sds(
    phase: int = 2,
    threshold_scale: float = 0.9,
    window: int = 3,
    min_frames: int = 1_000_000,
    max_frames_scale: float = 1.0,
) -> list[Stage]:
    """Static-to-dynamic stabilisation.

    Args:
        phase: 2 = the reference's 32-step lineage to the Phase II task; 1 = the reference's
            7-step Phase I curriculum (hold, periods 20/10/8 s from random phases, 7 then 5 s
            from the fixed start, then the Phase I task itself, trained to the run's budget).
        threshold_scale: promotion threshold as a fraction of the reference's best score.
        window: evaluations averaged for promotion.
        min_frames: frames every stage trains at least.
        max_frames_scale: a stage is promoted after this × the frames the reference ran it.
    """
    if phase == 1:
        # The reference's 7 steps (sds-reference.md §1a). Steps 06 (period 5 from the fixed
        # start) and 07 (the Phase I task) have the same params here, since PHASE_1 starts at
        # the fixed 3π/4 too; 06 promotes on the threshold, 07 trains to the run's budget.
        knobs = BaodingKnobs(phase=1)
        promotion = PromotionDefaults(METRIC, 0.9, window, int(min_frames), int(10e6))
        stages = sds_shape(
            knobs,
            PHASE_1,
            promotion,
            random_phase_speeds=[20, 10, 8],
            fixed_start_speeds=[7, 5],
            include_final=True,
            adjust={1: {"params": {"rsi_probability": 1.0}}},
        )
        stages[-1].criterion = Never()
        return stages
    if phase != 2:
        raise ValueError(f"phase must be 1 or 2, got {phase}")
    stages = sds_shape(
        BaodingKnobs(phase=2),
        dataclasses.replace(PHASE_1, task="ccw"),
        _promotion(window, min_frames),
        **_LINEAGE_SHAPE,
        adjust=_LINEAGE_ADJUST,
        after_final=_LINEAGE_AFTER_FINAL,
    )
    assert len(stages) == len(REFERENCE_STEPS)
    for stage, (frames, score) in zip(stages, reference_scores(), strict=True):
        if stage is stages[-1]:
            stage.criterion = Never()  # the final task trains to the run's frame budget
            continue
        stage.criterion = _promotion(window, min(int(min_frames), int(0.5 * frames))).build(
            threshold=_threshold(score, threshold_scale),
            max_frames=int(max_frames_scale * frames),
        )
    return stages


def _tail(phase: int) -> dict[str, Any]:
    """The randomisation stages every Phase II curriculum ends with (none in Phase I)."""
    if phase == 1:
        return {"target_levels": [], "physics_levels": []}
    return {"target_levels": _LINEAGE_SHAPE["target_levels"], "physics_levels": [1.0]}


def _ablation(
    phase: int,
    random_phase_speeds: Sequence[Any],
    fixed_start_speeds: Sequence[Any],
    threshold: float,
    window: int,
    min_frames: int,
    max_frames: int,
) -> list[Stage]:
    knobs = BaodingKnobs(phase=phase)
    base = PHASE_1 if phase == 1 else dataclasses.replace(PHASE_1, task="random")
    promotion = PromotionDefaults(METRIC, threshold, window, int(min_frames), int(max_frames))
    stages = sds_shape(
        knobs,
        base,
        promotion,
        random_phase_speeds=random_phase_speeds,
        fixed_start_speeds=fixed_start_speeds,
        include_hold=False,
        **_tail(phase),
    )
    stages[-1].criterion = Never()
    return stages


def location_only(
    phase: int = 2,
    threshold: float = 0.8,
    window: int = 3,
    min_frames: int = 1_000_000,
    max_frames: int = 10_000_000,
) -> list[Stage]:
    """Figure 1G "location only": full speed from many start locations, no speed ramp.

    Random phases at the final speed (5 s in Phase I; the lineage's 4.5–5.5 s before its
    Phase II stages), then — in Phase II — the same target and physics randomisation as SDS.
    """
    speed = 5.0 if phase == 1 else (4.5, 5.5)
    return _ablation(phase, [speed], [], threshold, window, min_frames, max_frames)


def speed_only(
    phase: int = 2,
    threshold: float = 0.8,
    window: int = 3,
    min_frames: int = 1_000_000,
    max_frames: int = 10_000_000,
) -> list[Stage]:
    """Figure 1G "speed only": the target speed rises from the single fixed start.

    No hold and no random phases: Phase I runs periods 20, 10, 8, 7 then the task; Phase II
    the lineage's fixed-start periods 30 ... 4.5–5.5 s then the SDS randomisation stages.
    """
    speeds = (
        [20, 10, 8, 7] if phase == 1 else [30, 25, 20, 15, *_LINEAGE_SHAPE["fixed_start_speeds"]]
    )
    return _ablation(phase, [], speeds, threshold, window, min_frames, max_frames)


def none(phase: int = 2) -> list[Stage]:
    """No curriculum: the Phase I or Phase II task from the start (Figure 1G "none")."""
    if phase not in (1, 2):
        raise ValueError(f"phase must be 1 or 2, got {phase}")
    return single_stage("final", PHASE_1 if phase == 1 else PHASE_2)
