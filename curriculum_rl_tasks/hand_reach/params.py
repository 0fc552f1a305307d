"""Hand-reach parameters: the curriculum knobs (:class:`HandReachParams`), the run-wide env
options (:class:`HandReachEnvConfig`) and the preset :data:`MYOSUITE` (``myoHandReachRandom-v0``).

Plain frozen dataclasses with flat fields, as Baoding's: a curriculum stage changes a knob by name
and instances hash and compare by value.
"""

from __future__ import annotations

from dataclasses import dataclass

from curriculum_rl_tasks.myohand.free_hand_env import FreeHandEnvConfig

# myoHandReachRandom-v0's target boxes (world frame, m), one per fingertip in TIP_SITES order
# (thumb, index, middle, ring, little): (low xyz, high xyz). MyoSuite 3.0.0,
# envs/myo/tasks/basic/__init__.py; they surround the fingertips of a mid-range pose.
_BOXES = (  # (MyoSuite's reference tip position, minus extent, plus extent), per tip
    ((-0.165, -0.537, 1.495), (0.020, 0.040, 0.040), (0.040, 0.020, 0.040)),  # thumb
    ((-0.151, -0.547, 1.455), (0.040, 0.020, 0.010), (0.040, 0.020, 0.010)),  # index
    ((-0.146, -0.547, 1.447), (0.040, 0.020, 0.010), (0.040, 0.020, 0.010)),  # middle
    ((-0.148, -0.543, 1.445), (0.040, 0.020, 0.010), (0.040, 0.020, 0.010)),  # ring
    ((-0.148, -0.528, 1.434), (0.040, 0.020, 0.010), (0.040, 0.020, 0.010)),  # little
)
TARGET_BOXES: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = tuple(
    (tuple(c - m for c, m in zip(ref, minus, strict=True)),
     tuple(c + q for c, q in zip(ref, plus, strict=True)))
    for ref, minus, plus in _BOXES
)  # fmt: skip
# MyoSuite's multi-site reach thresholds for 5 tips: near = 0.0125 * 5, far = far_th 0.075 * 5.
NEAR_THRESHOLD = 0.0125 * 5
FAR_THRESHOLD = 0.075 * 5


@dataclass(frozen=True)
class HandReachParams:
    """One curriculum stage's task parameters (applied at each env's next episode start)."""

    # Target region r: per fingertip, target = tip0 + r (U(box) - tip0), tip0 = the tip at the
    # start pose (the open hand); 1 = MyoSuite's boxes, 0 = the start positions themselves.
    target_region: float = 1.0
    # A step is solved when the reach error ||targets - tips|| (15-D, m) is below this.
    reach_threshold: float = NEAR_THRESHOLD
    # The second bonus is paid below bonus_factor * reach_threshold.
    bonus_factor: float = 2.0
    # Penalty and termination (MyoSuite's "done") when the reach error exceeds this (m) ...
    far_threshold: float = FAR_THRESHOLD
    # ... from this (1-based) step on (MyoSuite: time > 2 dt, true from step 2 in floating point).
    far_check_step: int = 2
    # Reward weight of reach = -||targets - tips||.
    weight_reach: float = 1.0
    # Reward weight of bonus = (err < bonus_factor thd) + (err < thd).
    weight_bonus: float = 4.0
    # Reward weight of penalty = -(err > far_threshold).
    weight_penalty: float = 50.0
    # Reward weight of act_reg = -||act|| / 39 (MyoSuite computes it, weight 0).
    weight_act_reg: float = 0.0
    # Reward weight of solved = (err < thd).
    weight_solved: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.target_region <= 1.0:
            raise ValueError(f"target_region must be in [0, 1], got {self.target_region}")
        if self.reach_threshold <= 0.0 or self.bonus_factor < 1.0:
            raise ValueError("reach_threshold must be > 0 and bonus_factor >= 1")
        if self.far_threshold <= self.reach_threshold:
            raise ValueError("far_threshold must exceed reach_threshold")
        if self.far_check_step < 1:
            raise ValueError(f"far_check_step must be >= 1, got {self.far_check_step}")


@dataclass(frozen=True)
class HandReachEnvConfig(FreeHandEnvConfig):
    """Run-wide options of the hand-reach env (see :class:`FreeHandEnvConfig`; defaults:
    MyoSuite's composed hand, joint observations, sigmoid muscle map, 100 steps of 20 ms)."""


# myoHandReachRandom-v0 (MyoSuite 3.0.0): the five boxes, open-hand start, near 0.0625, far
# 0.375 from step 2, weights reach 1, bonus 4, penalty 50.
MYOSUITE = HandReachParams()
