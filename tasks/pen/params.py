"""Pen-twirl parameters: the curriculum knobs (:class:`PenParams`), the run-wide env options
(:class:`PenEnvConfig`) and the presets :data:`PAPER` (the paper's Pen task, trained in the
Lattice repository) and :data:`MYOSUITE` (MyoSuite's ``myoHandPenTwirlRandom-v0`` reward).

Plain frozen dataclasses with flat fields, like Baoding's: a curriculum stage changes a knob by
name (YAML lists arrive as tuples), and instances hash and compare by value. Ranges are
``(min, max)`` tuples drawn uniformly once per episode; a degenerate range is a constant.
"""

from __future__ import annotations

from dataclasses import dataclass

from curriculum_rl_tasks.myohand import COLLISION_MODES, LEGACY_SKIN_SOLIMP, HandOptions

Range = tuple[float, float]

# Reward terms, in the order of PenEnv.terms and of the weight_* fields below.
REWARD_TERMS = (
    "pos_align", "rot_align", "pos_align_diff", "rot_align_diff", "alive", "act_reg", "drop",
    "bonus", "solved",
)  # fmt: skip


@dataclass(frozen=True)
class PenParams:
    """One curriculum stage's task parameters (applied at each env's next episode start).

    Defaults are :data:`PAPER`, the Lattice repository's ``CustomMyoHandPenTwirlRandom``
    (goal Euler angles x, y in U(-1, 1), z = 0; progress rewards).
    """

    # Goal orientation: intrinsic x-y'-z'' Euler angles (U(min, max), U(min, max), 0) per
    # episode; the goal is the direction of the pen's axis (bottom -> top).
    goal_rot: Range = (-1.0, 1.0)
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

    def __post_init__(self) -> None:
        for name in ("goal_rot", "rsi_distance"):
            r = getattr(self, name)
            if len(r) != 2 or not r[0] <= r[1]:
                raise ValueError(f"{name} must be a (min, max) range with min <= max: {r!r}")
        if not 0.0 <= self.rsi_probability <= 1.0:
            raise ValueError(f"rsi_probability must be in [0, 1], got {self.rsi_probability}")
        if not 0.0 <= self.rsi_distance[0] <= self.rsi_distance[1] <= 1.0:
            raise ValueError(f"rsi_distance must lie in [0, 1], got {self.rsi_distance!r}")
        if not -1.0 <= self.solved_cosine < 1.0 or self.drop_threshold <= 0.0:
            raise ValueError("solved_cosine must be in [-1, 1) and drop_threshold > 0")

    @property
    def weights(self) -> tuple[float, ...]:
        """The reward weights in :data:`REWARD_TERMS` order."""
        return tuple(getattr(self, f"weight_{t}") for t in REWARD_TERMS)


@dataclass(frozen=True)
class PenEnvConfig:
    """Run-wide options of the pen env (not changed by curriculum stages)."""

    # "joints" (MyoSuite's 83-dim layout) or "proprio" (the hand's joint angles replaced by
    # muscle length/velocity/force, 177-dim).
    observation: str = "joints"
    # "sigmoid" (MyoSuite: 1/(1+exp(-5(a-0.5)))) or "linear" ((a+1)/2) muscle excitation map.
    action_mapping: str = "sigmoid"
    # Threads stepping the physics of the batch (mj_step releases the GIL).
    physics_threads: int = 1
    # Physics substeps per control step (0.002 s each: 100 Hz control, MyoSuite's and Lattice's).
    frame_skip: int = 5
    # Control steps per episode (truncation): the paper's and Lattice's 100 (MyoSuite's id: 50).
    episode_steps: int = 100
    # Armature (kg m^2) of the object's three hinges (MyoSuite: 0). They are Euler angles: at
    # gimbal lock their mass matrix is singular, the outer angles' rates blow up (1e6 rad/s) and
    # the physics can go unstable; 1e-6 (1% of the smallest object inertia, 1e-4) keeps it
    # regular. The object's dynamics change by about that 1%.
    object_hinge_armature: float = 1e-6
    # The hand build (curriculum_rl_tasks.myohand.HandOptions; defaults: MyoSuite's legacy hand,
    # the seed of its hand_pen recipe). Inertia floor (kg m^2) of every body, None = myo-sim's.
    hand_inertia_floor: float | None = 1e-4
    # "legacy" (MyoSuite's skin set, self-collision), "myosim" (as built) or "palm" (palm skins).
    hand_collision: str = "legacy"
    # solimp of the hand's collision geoms; None keeps myo-sim's.
    hand_skin_solimp: tuple[float, ...] | None = LEGACY_SKIN_SOLIMP
    # Restore the legacy lunate mass (~14.2 g of pruned wrap geometry).
    hand_lunate_phantom_mass: bool = True
    # Place the forearm where MyoSuite's legacy hand is (the pen follows the hand either way).
    hand_legacy_placement: bool = True
    # Legacy radius inertia instead of myo-sim's 1e-3 floor.
    hand_legacy_radius_inertia: bool = True
    # Legacy thumb-CMC ranges and little-finger DIP axis.
    hand_legacy_kinematics: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.hand_skin_solimp, list):  # from YAML / OmegaConf
            object.__setattr__(self, "hand_skin_solimp", tuple(self.hand_skin_solimp))
        if self.hand_collision not in COLLISION_MODES:
            raise ValueError(
                f"hand_collision must be one of {COLLISION_MODES}, got {self.hand_collision!r}"
            )
        if self.observation not in ("joints", "proprio"):
            raise ValueError(f"observation must be 'joints' or 'proprio', got {self.observation!r}")
        if self.action_mapping not in ("sigmoid", "linear"):
            raise ValueError(
                f"action_mapping must be 'sigmoid' or 'linear', got {self.action_mapping!r}"
            )
        if self.physics_threads < 1 or self.frame_skip < 1 or self.episode_steps < 1:
            raise ValueError("physics_threads, frame_skip and episode_steps must be >= 1")
        if self.object_hinge_armature < 0.0:
            raise ValueError(
                f"object_hinge_armature must be >= 0, got {self.object_hinge_armature}"
            )

    @property
    def hand(self) -> HandOptions:
        """The :class:`HandOptions` these fields describe."""
        return HandOptions(
            inertia_floor=self.hand_inertia_floor,
            collision=self.hand_collision,
            skin_solimp=self.hand_skin_solimp,  # type: ignore[arg-type]
            lunate_phantom_mass=self.hand_lunate_phantom_mass,
            legacy_placement=self.hand_legacy_placement,
            legacy_radius_inertia=self.hand_legacy_radius_inertia,
            legacy_kinematics=self.hand_legacy_kinematics,
        )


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
