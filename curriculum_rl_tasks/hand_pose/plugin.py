"""The hand-pose task plugin (entry point ``hand_pose`` in ``curriculum_rl.tasks``)."""

from __future__ import annotations

from pathlib import Path

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_tasks.hand_pose import curricula
from curriculum_rl_tasks.hand_pose.env import PRESETS, make_env
from curriculum_rl_tasks.hand_pose.params import HandPoseEnvConfig, HandPoseParams
from curriculum_rl_tasks.hand_pose.render import render

PLUGIN = TaskPlugin(
    name="hand_pose",
    description="reach random target poses of the MyoHand's 23 joints (MyoSuite HandPoseRandom)",
    params_type=HandPoseParams,
    env_config_type=HandPoseEnvConfig,
    make_env=make_env,
    metrics=(
        MetricSpec("solved_fraction", "fraction of the 100 steps with pose error below threshold"),
        MetricSpec("pose_error", "||target - qpos|| (23 joints, rad) after the last step", False),
        MetricSpec("effort", "mean over steps of ||muscle activation|| / 39", False),
    ),
    primary_metric="solved_fraction",
    curricula={
        "target_distance": curricula.target_distance,
        "half_range": curricula.half_range,
        "none": curricula.none,
    },
    default_curriculum="target_distance",
    variants=dict(PRESETS),
    render=render,
    config_dir=Path(__file__).parent / "conf",
    # The paper's "Control" dataset: 1,000 episodes of the control (half-range) task.
    recording_presets={"control": (("paper", 1000),)},
)
