"""The hand-reach task plugin (entry point ``hand_reach`` in ``curriculum_rl.tasks``)."""

from __future__ import annotations

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_tasks.hand_reach import curricula
from curriculum_rl_tasks.hand_reach.env import PRESETS, HandReachEnv
from curriculum_rl_tasks.hand_reach.params import HandReachEnvConfig, HandReachParams
from curriculum_rl_tasks.hand_reach.render import render
from curriculum_rl_tasks.myohand.hand_env import hand_run_config

PLUGIN = TaskPlugin(
    name="hand_reach",
    description="five MyoHand fingertips to five random targets (MyoSuite HandReachRandom)",
    params_type=HandReachParams,
    env_config_type=HandReachEnvConfig,
    env_type=HandReachEnv,
    metrics=(
        MetricSpec("solved_fraction", "fraction of the 100 steps with reach error below 0.0625 m"),
        MetricSpec("reach_error", "||targets - tips|| (15-D, m) after the last step", False),
        MetricSpec("effort", "mean over steps of ||muscle activation|| / 39", False),
    ),
    primary_metric="solved_fraction",
    curricula={"target_region": curricula.target_region, "none": curricula.none},
    default_curriculum="target_region",
    variants=dict(PRESETS),
    render=render,
    # The reference's PPO settings; it trained hand reach for 15M frames.
    run_config=hand_run_config(total_frames=15_000_000),
    # The paper's hand-reach dataset: 1,000 episodes.
    recording_presets={"hand_reach": (("myosuite", 1000),)},
)
