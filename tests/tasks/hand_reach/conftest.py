"""Shared helpers for the hand-reach tests."""

from __future__ import annotations

from curriculum_rl_tasks.hand_reach.env import OBS_LAYOUT, HandReachEnv
from curriculum_rl_tasks.hand_reach.params import MYOSUITE, HandReachEnvConfig
from tests.tasks.helpers import env_fixture

J = OBS_LAYOUT["joints"]

# ``make_env(n, params, seed=0, **config)``; closes the envs after the test.
make_env = env_fixture(HandReachEnv, HandReachEnvConfig, MYOSUITE)
