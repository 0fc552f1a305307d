"""Shared helpers for the hand-pose tests."""

from __future__ import annotations

from curriculum_rl_tasks.hand_pose.env import OBS_LAYOUT, HandPoseEnv
from curriculum_rl_tasks.hand_pose.params import MYOSUITE, HandPoseEnvConfig
from tests.tasks.helpers import env_fixture

J = OBS_LAYOUT["joints"]

# ``make_env(n, params, seed=0, **config)``; closes the envs after the test.
make_env = env_fixture(HandPoseEnv, HandPoseEnvConfig, MYOSUITE)
