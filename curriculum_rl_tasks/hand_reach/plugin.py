"""The hand-reach task plugin (entry point ``hand_reach`` in ``curriculum_rl.tasks``)."""

from __future__ import annotations

from pathlib import Path

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_tasks.hand_reach import curricula
from curriculum_rl_tasks.hand_reach.env import PRESETS, make_env
from curriculum_rl_tasks.hand_reach.params import HandReachEnvConfig, HandReachParams
from curriculum_rl_tasks.hand_reach.render import render

PLUGIN = TaskPlugin(
    name="hand_reach",
    description="five MyoHand fingertips to five random targets (MyoSuite HandReachRandom)",
    params_type=HandReachParams,
    env_config_type=HandReachEnvConfig,
    make_env=make_env,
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
    config_dir=Path(__file__).parent / "conf",
    # The paper's hand-reach dataset: 1,000 episodes.
    recording_presets={"hand_reach": (("myosuite", 1000),)},
)
