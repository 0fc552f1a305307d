"""Die-reorientation parameters: the curriculum knobs (:class:`ReorientParams`), the run-wide env
options (:class:`ReorientEnvConfig`) and the presets :data:`PAPER` (the paper's Reorient
task, trained in the Lattice repository), :data:`MYOSUITE_P1` and :data:`MYOSUITE_P2` (MyoSuite's
``myoChallengeDieReorientP1/P2-v0``).

Plain frozen dataclasses with flat fields, like Baoding's: a curriculum stage changes a knob by
name (YAML lists arrive as tuples), and instances hash and compare by value. Ranges are
``(min, max)`` tuples drawn uniformly once per episode; a degenerate range is a constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from curriculum_rl_tasks.myohand.object_env import ObjectEnvConfig, ObjectParams

Range = tuple[float, float]

# The legacy die (MyoSuite's myohand_die.xml): 108 g, friction (1, 0.005, 1e-4) on all geoms.
NOMINAL_MASS = 0.108
NOMINAL_FRICTION = (1.0, 0.005, 0.0001)

# Reward terms, in the order of ReorientEnv.terms and of the weight_* fields below.
REWARD_TERMS = (
    "pos_dist", "rot_dist", "pos_dist_diff", "rot_dist_diff", "alive", "solved", "bonus",
    "act_reg", "penalty",
)  # fmt: skip


@dataclass(frozen=True)
class ReorientParams(ObjectParams):
    """One curriculum stage's task parameters (applied at each env's next episode start).

    Defaults are :data:`PAPER`, the Lattice repository's ``CustomMyoChallengeDieReorientP2``
    (goal orientation within +-pi/4 per Euler angle, goal at the start position, nominal die).
    """

    # Goal position offset (m) from the die's start, each world axis U(min, max) per episode.
    goal_pos: Range = (0.0, 0.0)
    # Goal orientation: each intrinsic x-y'-z'' Euler angle U(min, max) (rad) per episode.
    goal_rot: Range = (-0.25 * math.pi, 0.25 * math.pi)
    # P(reference-state init): the die starts partway between its default pose and the goal.
    rsi_probability: float = 0.0
    # RSI start: U(min, max) fraction of the way from the goal back to the default start
    # (0 = on the goal, i.e. hold it; 1 = the default start). Orientation by slerp.
    rsi_distance: Range = (0.0, 1.0)
    # Die size change (m): every half-size and edge offset + U(-s, s) per episode (P2: 0.007).
    size_change: float = 0.0
    # Die mass range (kg) per episode; the inertia scales with it (MyoSuite 3.0.0).
    mass: Range = (NOMINAL_MASS, NOMINAL_MASS)
    # Friction = nominal (1, 0.005, 1e-4) + U(-delta, delta) per coefficient and episode.
    friction_delta: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # A step is solved when ||pos_err|| < pos_threshold (m) and ||rot_err|| < rot_threshold.
    pos_threshold: float = 0.025
    rot_threshold: float = 0.262
    # The episode ends (dropped) when ||pos_err|| > drop_threshold (m).
    drop_threshold: float = 0.2
    # Reward weights (the reference's: pos 2, rot 0.2, pos_diff 100, rot_diff 10, alive 1,
    # solved 2). pos_dist = -||pos_err||, rot_dist = -||rot_err||.
    weight_pos_dist: float = 2.0
    weight_rot_dist: float = 0.2
    # pos_dist_diff = ||pos_err|| of the previous step - this step's (progress; reset = step 0).
    weight_pos_dist_diff: float = 100.0
    # rot_dist_diff = ||rot_err|| of the previous step - this step's.
    weight_rot_dist_diff: float = 10.0
    # alive = 1 while not dropped.
    weight_alive: float = 1.0
    # solved = the step's solved flag.
    weight_solved: float = 2.0
    # bonus = 1(||pos_err|| < 2 pos_threshold) + 1(||pos_err|| < pos_threshold) (MyoSuite's).
    weight_bonus: float = 0.0
    # act_reg = -||act|| / 39.
    weight_act_reg: float = 0.0
    # penalty = -1 when dropped (MyoSuite's).
    weight_penalty: float = 0.0

    # The reward terms of `weights` (a class attribute, not a field).
    reward_terms = REWARD_TERMS

    def __post_init__(self) -> None:
        self._check_ranges_and_rsi(("goal_pos", "goal_rot", "mass", "rsi_distance"))
        if self.mass[0] <= 0.0:
            raise ValueError(f"mass must be positive, got {self.mass!r}")
        if not 0.0 <= self.size_change < 0.0235:
            raise ValueError(f"size_change must be in [0, 0.0235) m, got {self.size_change}")
        if len(self.friction_delta) != 3 or any(
            not 0.0 <= dl <= nom
            for dl, nom in zip(self.friction_delta, NOMINAL_FRICTION, strict=False)
        ):
            raise ValueError(
                f"friction_delta must be 3 values in [0, nominal], got {self.friction_delta!r}"
            )
        if min(self.pos_threshold, self.rot_threshold, self.drop_threshold) <= 0.0:
            raise ValueError("pos_threshold, rot_threshold and drop_threshold must be > 0")


@dataclass(frozen=True)
class ReorientEnvConfig(ObjectEnvConfig):
    """Run-wide options of the die env (not changed by curriculum stages; see
    :class:`~curriculum_rl_tasks.myohand.object_env.ObjectEnvConfig`).

    ``observation``: "joints" is MyoSuite's 102-dim layout, "proprio" (the hand's joint angles
    and velocities replaced by muscle length/velocity/force) 174-dim. The hand build defaults to
    MyoSuite's legacy hand, which myohand_die.xml uses (the die follows the hand either way).
    """

    # Physics substeps per control step (0.002 s each: 100 Hz control, MyoSuite's and Lattice's).
    frame_skip: int = 5
    # Control steps per episode (truncation).
    episode_steps: int = 150


# The paper's Reorient task (Lattice's CustomMyoChallengeDieReorientP2, main_reorient.py).
PAPER = ReorientParams()

_MYOSUITE_WEIGHTS = {
    "weight_pos_dist": 100.0, "weight_rot_dist": 1.0, "weight_pos_dist_diff": 0.0,
    "weight_rot_dist_diff": 0.0, "weight_alive": 0.0, "weight_solved": 0.0,
}  # fmt: skip

# MyoSuite's myoChallengeDieReorientP1-v0: goal +-1 cm, +-1.57 rad, nominal die.
MYOSUITE_P1 = ReorientParams(goal_pos=(-0.01, 0.01), goal_rot=(-1.57, 1.57), **_MYOSUITE_WEIGHTS)

# MyoSuite's myoChallengeDieReorientP2-v0: goal +-2 cm, +-3.14 rad, die size +-7 mm, mass
# 50-250 g, friction nominal +-(0.2, 0.001, 2e-5).
MYOSUITE_P2 = ReorientParams(
    goal_pos=(-0.02, 0.02),
    goal_rot=(-3.14, 3.14),
    size_change=0.007,
    mass=(0.05, 0.25),
    friction_delta=(0.2, 0.001, 2e-5),
    **_MYOSUITE_WEIGHTS,
)
