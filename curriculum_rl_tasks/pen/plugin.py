"""The pen-twirl task plugin (entry point ``pen`` in ``curriculum_rl.tasks``)."""

from __future__ import annotations

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_tasks.myohand.hand_env import hand_run_config
from curriculum_rl_tasks.pen import curricula
from curriculum_rl_tasks.pen.env import PenEnv
from curriculum_rl_tasks.pen.params import MYOSUITE, PAPER, PenEnvConfig, PenParams
from curriculum_rl_tasks.pen.render import render

VARIANTS = {
    "paper": PAPER,  # the paper's Pen task (the curricula's final stage)
    "myosuite": MYOSUITE,  # MyoSuite myoHandPenTwirlRandom-v0's reward (same goals)
}

PLUGIN = TaskPlugin(
    name="pen",
    description="twirl a pen in the MyoHand to a goal orientation without dropping it (39 muscles)",
    params_type=PenParams,
    env_config_type=PenEnvConfig,
    env_type=PenEnv,
    metrics=(
        MetricSpec(
            "solved_fraction",
            "fraction of the 100 steps with the pen's axis on the goal (cos > 0.95)",
        ),
        MetricSpec(
            "success", "1 if the pen was on the goal for more than 5 steps (MyoSuite's rule)"
        ),
        MetricSpec("effort", "mean over steps of ||muscle activation|| / 39", False),
        MetricSpec(
            "final_pos_dist", "distance (m) of the pen from its start at the last step", False
        ),
        MetricSpec("final_rot_cos", "cosine of pen and goal axes at the episode's last step"),
    ),
    primary_metric="solved_fraction",
    curricula={
        "sds": curricula.sds,
        "range_only": curricula.range_only,
        "goal_distance": curricula.goal_distance,
        "none": curricula.none,
    },
    default_curriculum="sds",
    variants=VARIANTS,
    render=render,
    # The project's PPO settings (the core's defaults); episodes are 100 steps (1 s at 100 Hz).
    run_config=hand_run_config(total_frames=20_000_000),
    # The paper's pen.h5: 1,000 episodes of its task (Figures 5 and S5).
    recording_presets={"pen": (("paper", 1000),)},
)
