"""The hand-pose task plugin (entry point ``hand_pose`` in ``curriculum_rl.tasks``)."""

from __future__ import annotations

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_tasks.hand_pose import curricula
from curriculum_rl_tasks.hand_pose.env import PRESETS, HandPoseEnv
from curriculum_rl_tasks.hand_pose.params import HandPoseEnvConfig, HandPoseParams
from curriculum_rl_tasks.hand_pose.render import render
from curriculum_rl_tasks.myohand.hand_env import hand_run_config

PLUGIN = TaskPlugin(
    name="hand_pose",
    description="reach random target poses of the MyoHand's 23 joints (MyoSuite HandPoseRandom)",
    params_type=HandPoseParams,
    env_config_type=HandPoseEnvConfig,
    env_type=HandPoseEnv,
    metrics=(
        MetricSpec("solved_fraction", "fraction of the 100 steps with pose error below threshold"),
        MetricSpec("pose_error", "||target - qpos|| (23 joints, rad) after the last step", False),
        MetricSpec("effort", "mean over steps of ||muscle activation|| / 39", False),
    ),
    primary_metric="solved_fraction",
    curricula={
        "target_distance": curricula.target_distance,
        "init_distance": curricula.init_distance,
        "tolerance": curricula.tolerance,
        "target_pool": curricula.target_pool,
        "half_range": curricula.half_range,
        "none": curricula.none,
    },
    default_curriculum="target_distance",
    variants=dict(PRESETS),
    render=render,
    # The reference's PPO settings; it trained the control task for 20M frames.
    run_config=hand_run_config(total_frames=20_000_000),
    # The paper's "Control" dataset: 1,000 episodes of the control (half-range) task.
    recording_presets={"control": (("paper", 1000),)},
)
