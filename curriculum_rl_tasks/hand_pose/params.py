"""Hand-pose parameters: the curriculum knobs (:class:`HandPoseParams`), the run-wide env options
(:class:`HandPoseEnvConfig`) and the presets :data:`MYOSUITE` (``myoHandPoseRandom-v0``) and
:data:`PAPER` (the reference's "control" task: targets in half of each range around rest).

Plain frozen dataclasses with flat fields, as Baoding's: a curriculum stage changes a knob by name
and instances hash and compare by value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from curriculum_rl_tasks.myohand.free_hand_env import FreeHandEnvConfig

STARTS = ("random", "rest")

# myoHandPoseRandom-v0's target ranges: per joint the min and max over MyoSuite's 10 ASL
# (American sign language) poses, in the composed hand's joint order (MyoSuite 3.0.0,
# envs/myo/tasks/basic/__init__.py: cmc_flexion_r at index 3, cmc_abduction_r at 4). The wrist
# (0-2) and mcp3_abduction_r (12) are 0 in every pose. A few bounds exceed the joint range by
# < 3e-4 rad (MyoSuite's rounding of pi/2, pi/4, 15 deg); they are kept as they are.
ASL_LOW: tuple[float, ...] = (
    0.0, 0.0, 0.0, -0.147495, 0.0248, -0.7854, -1.309, 0.366605, -0.006982, 0.128305,
    0.111722, 0.39275, 0.0, 0.18852, 0.117825, 0.306345, -0.204204, 0.0, 0.06284, 0.21994,
    -0.2618, 0.18852, 0.01571,
)  # fmt: skip
ASL_HIGH: tuple[float, ...] = (
    0.0, 0.0, 0.0, 0.28272, 0.6392, 0.01569, -0.0262045, 1.30045, 0.010473, 1.45492,
    0.998897, 1.48459, 0.0, 1.45318, 1.44532, 1.571, -0.010472, 1.52387, 1.45318, 1.48459,
    -0.068068, 1.571, 1.571,
)  # fmt: skip
# MyoSuite's pose thresholds: bonus at pose_thd and 1.5 pose_thd, penalty/done above 2 pi.
MYOSUITE_POSE_THRESHOLD = 0.7
FAR_THRESHOLD = 2.0 * math.pi
# The largest target pool (see HandPoseParams.target_pool).
MAX_TARGET_POOL = 4096


@dataclass(frozen=True)
class HandPoseParams:
    """One curriculum stage's task parameters (applied at each env's next episode start)."""

    # Target distance d: per joint, target = start + d (U(ASL_LOW, ASL_HIGH) - start); 1 = the
    # full ASL range (MyoSuite), 0.5 from the rest start = the paper's half range around rest.
    target_distance: float = 1.0
    # Target pool: 0 = a fresh full-range draw per episode (MyoSuite); k > 0 = one of the first
    # k draws of a fixed sequence (the same on every machine and seed; nested, so a pool of 16
    # holds the pool of 4), picked uniformly per episode.
    target_pool: int = 0
    # Start pose: "random" = U(joint range) per joint (MyoSuite's reset_type "random"), "rest" =
    # qpos0, all joints 0, the open hand (reset_type "init").
    start: str = "random"
    # SDS-like reset (the reference's reset_type "sds"): the hand starts at (1 - d) target + d
    # start; 1 = at the start as drawn, 0 = on the target.
    init_distance: float = 1.0
    # A step is solved when the pose error ||target - qpos|| (23 joints, rad) is below this.
    pose_threshold: float = MYOSUITE_POSE_THRESHOLD
    # The second bonus is paid below bonus_factor * pose_threshold.
    bonus_factor: float = 1.5
    # Penalty and termination (MyoSuite's "done") when the pose error exceeds this (rad).
    far_threshold: float = FAR_THRESHOLD
    # Reward weight of pose = -||target - qpos||.
    weight_pose: float = 1.0
    # Reward weight of bonus = (err < thd) + (err < bonus_factor thd).
    weight_bonus: float = 4.0
    # Reward weight of penalty = -(err > far_threshold).
    weight_penalty: float = 50.0
    # Reward weight of act_reg = -||act|| / 39.
    weight_act_reg: float = 1.0
    # Reward weight of solved = (err < thd) (the reference's "solved" term).
    weight_solved: float = 0.0

    def __post_init__(self) -> None:
        if self.start not in STARTS:
            raise ValueError(f"start must be one of {STARTS}, got {self.start!r}")
        for name in ("target_distance", "init_distance"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {v}")
        if not 0 <= self.target_pool <= MAX_TARGET_POOL:
            raise ValueError(
                f"target_pool must be in [0, {MAX_TARGET_POOL}] (0 = fresh draws), "
                f"got {self.target_pool}"
            )
        if self.pose_threshold <= 0.0 or self.bonus_factor < 1.0:
            raise ValueError("pose_threshold must be > 0 and bonus_factor >= 1")
        if self.far_threshold <= self.pose_threshold:
            raise ValueError("far_threshold must exceed pose_threshold")


@dataclass(frozen=True)
class HandPoseEnvConfig(FreeHandEnvConfig):
    """Run-wide options of the hand-pose env (see :class:`FreeHandEnvConfig`; defaults:
    MyoSuite's composed hand, joint observations, sigmoid muscle map, 100 steps of 20 ms)."""


# myoHandPoseRandom-v0 (MyoSuite 3.0.0): full ASL target range, random start, pose_thd 0.7,
# weights pose 1, bonus 4, act_reg 1, penalty 50.
MYOSUITE = HandPoseParams()

# The paper's control task (Lattice's CustomMyoHandPoseRandom-v0, main_pose_hand.py): each joint's
# target in half of its ASL range towards rest (target_distance 0.5), the hand starting at rest
# (reset_type "init"), pose_thd 0.8, weights pose 1, penalty 1, solved 1 (bonus, act_reg 0).
# The paper's "RMSE < 7.34 deg" and "> 57.65 deg" are 0.8 and 2 pi divided by sqrt(39).
PAPER = HandPoseParams(
    target_distance=0.5,
    start="rest",
    pose_threshold=0.8,
    weight_pose=1.0,
    weight_bonus=0.0,
    weight_penalty=1.0,
    weight_act_reg=0.0,
    weight_solved=1.0,
)
