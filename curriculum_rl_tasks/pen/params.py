"""Pen-twirl parameters: the curriculum knobs (:class:`PenParams`), the run-wide env options
(:class:`PenEnvConfig`) and the presets :data:`PAPER` (the paper's Pen task, trained in the
Lattice repository) and :data:`MYOSUITE` (MyoSuite's ``myoHandPenTwirlRandom-v0`` reward).

Plain frozen dataclasses with flat fields, like Baoding's: a curriculum stage changes a knob by
name (YAML lists arrive as tuples), and instances hash and compare by value. Ranges are
``(min, max)`` tuples drawn uniformly once per episode; a degenerate range is a constant.
"""

from __future__ import annotations

from dataclasses import dataclass

from curriculum_rl_tasks.myohand.object_env import ObjectEnvConfig, ObjectParams

Range = tuple[float, float]

# Reward terms, in the order of PenEnv.terms and of the weight_* fields below.
REWARD_TERMS = (
    "pos_align", "rot_align", "pos_align_diff", "rot_align_diff", "alive", "act_reg", "drop",
    "bonus", "solved",
)  # fmt: skip


@dataclass(frozen=True)
class PenParams(ObjectParams):
    """One curriculum stage's task parameters (applied at each env's next episode start).

    Defaults are :data:`PAPER`, the Lattice repository's ``CustomMyoHandPenTwirlRandom``
    (goal Euler angles x, y in U(-1, 1), z = 0; progress rewards).
    """

    # Goal orientation: intrinsic x-y'-z'' Euler angles (U(min, max), U(min, max), 0) per
    # episode; the goal is the direction of the pen's axis (bottom -> top).
    goal_rot: Range = (-1.0, 1.0)
    # The goal is this fraction of the way from the pen's default orientation (lying across the
    # palm) to the drawn one (slerp): 0 = keep the pen as it lies, 1 = the drawn goal (the task).
    goal_distance: float = 1.0
    # P(reference-state init): the pen starts partway between its default pose and the goal.
    rsi_probability: float = 0.0
    # RSI start: U(min, max) fraction of the way from the goal orientation back to the default
    # one (0 = on the goal, i.e. hold it; 1 = the default start). Orientation by slerp.
    rsi_distance: Range = (0.0, 1.0)
    # A step is solved when cos(pen axis, goal axis) > solved_cosine and the pen is not dropped.
    solved_cosine: float = 0.95
    # Dropped (the episode ends) when the pen's centre is more than this (m) from its start.
    drop_threshold: float = 0.075
    # Reward weights (the reference's: pos_align_diff 100, rot_align_diff 100, solved 1).
    # pos_align = -||pen - start position||; rot_align = cos(pen axis, goal axis).
    weight_pos_align: float = 0.0
    weight_rot_align: float = 0.0
    # pos_align_diff = previous ||pos_err|| - this step's; rot_align_diff = cos - previous cos.
    weight_pos_align_diff: float = 100.0
    weight_rot_align_diff: float = 100.0
    # alive = 1 while not dropped.
    weight_alive: float = 0.0
    # act_reg = -||act|| / 39.
    weight_act_reg: float = 0.0
    # drop = -1 when dropped.
    weight_drop: float = 0.0
    # bonus = 1(cos > 0.9) + 5(cos > 0.95), while not dropped (MyoSuite's).
    weight_bonus: float = 0.0
    # solved = the step's solved flag.
    weight_solved: float = 1.0

    # The reward terms of `weights` (a class attribute, not a field).
    reward_terms = REWARD_TERMS

    def __post_init__(self) -> None:
        self._check_ranges_and_rsi(("goal_rot", "rsi_distance"))
        if not 0.0 <= self.goal_distance <= 1.0:
            raise ValueError(f"goal_distance must be in [0, 1], got {self.goal_distance}")
        if not -1.0 <= self.solved_cosine < 1.0 or self.drop_threshold <= 0.0:
            raise ValueError("solved_cosine must be in [-1, 1) and drop_threshold > 0")


@dataclass(frozen=True)
class PenEnvConfig(ObjectEnvConfig):
    """Run-wide options of the pen env (not changed by curriculum stages; see
    :class:`~curriculum_rl_tasks.myohand.object_env.ObjectEnvConfig`).

    ``observation``: "joints" is MyoSuite's 83-dim layout, "proprio" (the hand's joint angles
    replaced by muscle length/velocity/force) 177-dim. The hand build defaults to MyoSuite's
    legacy hand, the seed of its hand_pen recipe (the pen follows the hand either way).
    """

    # Physics substeps per control step (0.002 s each: 100 Hz control, MyoSuite's and Lattice's).
    frame_skip: int = 5
    # Control steps per episode (truncation): the paper's and Lattice's 100 (MyoSuite's id: 50).
    episode_steps: int = 100


# The paper's Pen task (Lattice's CustomMyoHandPenTwirlRandom, main_pen.py).
PAPER = PenParams()

# MyoSuite's myoHandPenTwirlRandom-v0 reward (pos_align 1, rot_align 1, act_reg 5, drop 5,
# bonus 10); its 50-step horizon is PenEnvConfig(episode_steps=50).
MYOSUITE = PenParams(
    weight_pos_align=1.0,
    weight_rot_align=1.0,
    weight_pos_align_diff=0.0,
    weight_rot_align_diff=0.0,
    weight_act_reg=5.0,
    weight_drop=5.0,
    weight_bonus=10.0,
    weight_solved=0.0,
)
