"""The die-reorientation task plugin (entry point ``reorient`` in ``curriculum_rl.tasks``)."""

from __future__ import annotations

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_tasks.myohand.hand_env import hand_run_config
from curriculum_rl_tasks.reorient import curricula
from curriculum_rl_tasks.reorient.env import ReorientEnv
from curriculum_rl_tasks.reorient.params import (
    MYOSUITE_P1,
    MYOSUITE_P2,
    PAPER,
    ReorientEnvConfig,
    ReorientParams,
)
from curriculum_rl_tasks.reorient.render import render

VARIANTS = {
    "paper": PAPER,  # the paper's Reorient task (the curricula's final stage)
    "P1": MYOSUITE_P1,  # MyoSuite myoChallengeDieReorientP1-v0
    "P2": MYOSUITE_P2,  # MyoSuite myoChallengeDieReorientP2-v0
}

PLUGIN = TaskPlugin(
    name="reorient",
    description=(
        "rotate a die to a goal orientation in the MyoHand's palm and hold it "
        "(MyoChallenge 2022, 39 muscles)"
    ),
    params_type=ReorientParams,
    env_config_type=ReorientEnvConfig,
    env_type=ReorientEnv,
    metrics=(
        MetricSpec(
            "solved_fraction",
            "fraction of the 150 steps with the die on the goal (position and orientation)",
        ),
        MetricSpec(
            "success", "1 if the die was on the goal for more than 5 steps (MyoSuite's score)"
        ),
        MetricSpec("effort", "mean over steps of ||muscle activation|| / 39", False),
        MetricSpec("final_pos_dist", "position error (m) at the episode's last step", False),
        MetricSpec("final_rot_dist", "Euler-angle error (rad) at the episode's last step", False),
    ),
    primary_metric="solved_fraction",
    curricula={
        "sds": curricula.sds,
        "range_only": curricula.range_only,
        "none": curricula.none,
    },
    default_curriculum="sds",
    variants=VARIANTS,
    render=render,
    # The project's PPO settings (the core's defaults); episodes are 150 steps (1.5 s at 100 Hz).
    run_config=hand_run_config(total_frames=20_000_000),
    # The paper's reorient.h5: 1,000 episodes of its task (Figures 5 and S5).
    recording_presets={"reorient": (("paper", 1000),)},
)
