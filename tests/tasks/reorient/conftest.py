"""Shared helpers for the die-reorientation tests."""

from __future__ import annotations

import dataclasses

from curriculum_rl_tasks.reorient.env import OBS_LAYOUT, ReorientEnv
from curriculum_rl_tasks.reorient.params import PAPER, ReorientEnvConfig
from tests.tasks.helpers import env_fixture

J = OBS_LAYOUT["joints"]
# Start on the goal (the SDS hold).
HOLD = dataclasses.replace(PAPER, rsi_probability=1.0, rsi_distance=(0.0, 0.0))

# ``make_env(n, params, seed=0, **config)``; closes the envs after the test.
make_env = env_fixture(ReorientEnv, ReorientEnvConfig, PAPER)
