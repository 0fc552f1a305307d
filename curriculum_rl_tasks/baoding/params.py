"""Baoding parameters: the curriculum knobs (:class:`BaodingParams`), the run-wide env options
(:class:`BaodingEnvConfig`) and the paper's Table 1 presets :data:`PHASE_1` / :data:`PHASE_2`.

Everything is a plain frozen dataclass with flat fields, so a curriculum stage changes a knob by
name (``period: [4, 6]`` in YAML arrives as a tuple) and instances hash and compare by value.
Ranges are ``(min, max)`` tuples drawn uniformly once per episode; a degenerate range is a
constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from curriculum_rl_tasks.myohand.hand_env import HandEnvConfig

Range = tuple[float, float]

# Task (condition) codes, as MyoSuite numbers them; reported per episode as ``condition``.
HOLD, CW, CCW = 0, 1, 2
CONDITION_NAMES = ("hold", "cw", "ccw")
TASKS = ("ccw", "cw", "hold", "random")
# Rotation sense of each condition code (angle increases counter-clockwise).
TASK_SIGN = {HOLD: 0.0, CW: -1.0, CCW: 1.0}

# A period of ``STATIC`` keeps the targets still (zero angular speed) whatever the task.
STATIC = math.inf
# Default start angle of target 1 (and of ball 1's place on the palm); target 2 is opposite.
START_ANGLE = 0.75 * math.pi

RSI_MODES = ("reference", "above_hand")
BALL_PHYSICS = ("reference_2022", "myosuite_3")

# Nominal ball (the legacy model's): radius (m), mass (kg), sliding/torsional/rolling friction.
NOMINAL_BALL_RADIUS = 0.022
NOMINAL_BALL_MASS = 0.043
NOMINAL_BALL_FRICTION = (1.0, 0.005, 0.0001)


@dataclass(frozen=True)
class BaodingParams:
    """One curriculum stage's task parameters (applied at each env's next episode start)."""

    # Target period (s): a float, a (min, max) range drawn per episode, or STATIC (= inf).
    period: float | Range = 5.0
    # "ccw", "cw", "hold" or "random" (uniform over the three, drawn per episode).
    task: str = "ccw"
    # Reference-state init: > 0 enables it (both start angles get a U(-pi, pi) phase in every
    # episode); the balls are relocated onto the targets with this probability (see
    # BaodingEnvConfig.rsi).
    rsi_probability: float = 0.0
    # Without RSI: target-1 start angle = 3pi/4 + U(-L, L), balls at default; None = U(0, 2pi).
    init_angle_limit: float | None = 0.0
    # P(start angle forced to 3pi/4, i.e. targets on the balls), checked before the limit rule.
    overlap_probability: float = 0.0
    # Range of the ellipse's x radius (m, in the target frame), drawn per episode.
    x_radius: Range = (0.025, 0.025)
    # Range of the ellipse's y radius (m), drawn per episode.
    y_radius: Range = (0.028, 0.028)
    # Range of each ball's mass (kg), drawn per ball and episode.
    ball_mass: Range = (NOMINAL_BALL_MASS, NOMINAL_BALL_MASS)
    # Range of each ball's radius (m), drawn per ball and episode.
    ball_radius: Range = (NOMINAL_BALL_RADIUS, NOMINAL_BALL_RADIUS)
    # Friction = nominal (1, 0.005, 1e-4) + U(-delta, delta) per coefficient, ball and episode.
    ball_friction_delta: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # noise_fingers n: thumb joints 4-6 + one U(+-10deg n), finger flexions + one U(0, 30deg n).
    finger_noise: float = 0.0
    # The episode ends when either ball's centre is below this world height (m).
    drop_threshold: float = 1.3
    # A step is solved when both balls are within this distance (m) of their targets.
    success_radius: float = 0.015
    # Reward weight of pos_dist_1 = -||target1 - ball1||.
    weight_pos_dist_1: float = 1.0
    # Reward weight of pos_dist_2 = -||target2 - ball2||.
    weight_pos_dist_2: float = 1.0
    # Reward weight of alive = 1 while no ball has dropped.
    weight_alive: float = 1.0
    # Reward weight of solved = (d1 < eps)(d2 < eps)(not dropped).
    weight_solved: float = 5.0
    # Reward weight of act_reg = -||act|| / 39.
    weight_act_reg: float = 0.0

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"task must be one of {TASKS}, got {self.task!r}")
        for name in ("rsi_probability", "overlap_probability"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {p}")
        lo, hi = period_range(self.period)
        if not 0.0 < lo <= hi:
            raise ValueError(f"period must be > 0 with min <= max, got {self.period!r}")
        for name in ("x_radius", "y_radius", "ball_mass", "ball_radius"):
            r = getattr(self, name)
            if len(r) != 2 or not 0.0 <= r[0] <= r[1]:
                raise ValueError(f"{name} must be a (min, max) range with 0 <= min <= max: {r!r}")
        if self.ball_radius[0] <= 0.0 or self.ball_mass[0] <= 0.0:
            raise ValueError("ball radius and mass must be positive")
        if len(self.ball_friction_delta) != 3 or any(
            not 0.0 <= dl <= nom
            for dl, nom in zip(self.ball_friction_delta, NOMINAL_BALL_FRICTION, strict=False)
        ):
            raise ValueError(
                "ball_friction_delta must be 3 values in [0, nominal], got "
                f"{self.ball_friction_delta!r}"
            )
        if self.init_angle_limit is not None and self.init_angle_limit < 0.0:
            raise ValueError(f"init_angle_limit must be >= 0 or None, got {self.init_angle_limit}")
        if self.finger_noise < 0.0 or self.success_radius <= 0.0:
            raise ValueError("finger_noise must be >= 0 and success_radius > 0")


def period_range(period: float | Range) -> Range:
    """``(min, max)`` of a period given as a float or a range."""
    if isinstance(period, (tuple, list)):
        if len(period) != 2:
            raise ValueError(f"period range must be (min, max), got {period!r}")
        return float(period[0]), float(period[1])
    return float(period), float(period)


@dataclass(frozen=True)
class BaodingEnvConfig(HandEnvConfig):
    """Run-wide options of the Baoding env (not changed by curriculum stages; see
    :class:`~curriculum_rl_tasks.myohand.hand_env.HandEnvConfig`).

    ``observation``: "joints" is the 86-dim MyoSuite layout, "proprio" (muscle
    length/velocity/force in place of the joint angles) 180-dim. The hand build defaults to
    MyoSuite's legacy hand physics on myo-sim's model.
    """

    # Physics substeps per control step (0.0025 s each: 40 Hz control).
    frame_skip: int = 10
    # Control steps per episode (truncation).
    episode_steps: int = 200
    # RSI as the reference code ran it ("reference": a random phase in every episode of an RSI
    # stage; with rsi_probability one zero-action step, then the balls' x, y onto the targets
    # at their start height, the hand back at its start pose, the step's muscle activation
    # kept) or "above_hand" (phase and relocation together with rsi_probability, balls put
    # RSI_CLEARANCE above the nearest hand collider, no zero-action step).
    rsi: str = "reference"
    # Ball randomisation: "reference_2022" (mass, size and friction written, derived constants
    # left at the nominal ball's, as the code that trained and scored the winner) or
    # "myosuite_3" (derived constants recomputed, as MyoSuite 3.0 recompiles the balls).
    ball_physics: str = "reference_2022"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.rsi not in RSI_MODES:
            raise ValueError(f"rsi must be one of {RSI_MODES}, got {self.rsi!r}")
        if self.ball_physics not in BALL_PHYSICS:
            raise ValueError(
                f"ball_physics must be one of {BALL_PHYSICS}, got {self.ball_physics!r}"
            )


# Table 1 of the paper (Phase I: the CCW task, nominal physics, targets starting on the balls).
PHASE_1 = BaodingParams(
    period=5.0,
    task="ccw",
    init_angle_limit=0.0,
    x_radius=(0.025, 0.025),
    y_radius=(0.028, 0.028),
    ball_mass=(0.043, 0.043),
    ball_radius=(0.022, 0.022),
    ball_friction_delta=(0.0, 0.0, 0.0),
    drop_threshold=1.3,
    success_radius=0.015,
)

# Table 1, Phase II: all three tasks, random target start, randomised radii, period and balls.
PHASE_2 = BaodingParams(
    period=(4.0, 6.0),
    task="random",
    init_angle_limit=None,
    x_radius=(0.020, 0.030),
    y_radius=(0.022, 0.032),
    ball_mass=(0.030, 0.300),
    ball_radius=(0.018, 0.024),
    ball_friction_delta=(0.2, 0.001, 2e-5),
    drop_threshold=1.25,  # the official P2 env's (and the lineage's steps 15-32); Table 1: 1.3
    success_radius=0.015,
)
