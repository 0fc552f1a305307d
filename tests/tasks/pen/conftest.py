"""Shared helpers for the pen-twirl tests."""

from __future__ import annotations

import dataclasses

from curriculum_rl_tasks.pen.env import OBS_LAYOUT, PenEnv
from curriculum_rl_tasks.pen.params import PAPER, PenEnvConfig
from tests.tasks.helpers import env_fixture

J = OBS_LAYOUT["joints"]
# A pen that never counts as dropped, for checks that need whole episodes.
NO_DROP = dataclasses.replace(PAPER, drop_threshold=1e9)
# Start on the goal (the SDS hold).
HOLD = dataclasses.replace(PAPER, rsi_probability=1.0, rsi_distance=(0.0, 0.0))

# ``make_env(n, params, seed=0, **config)``; closes the envs after the test.
make_env = env_fixture(PenEnv, PenEnvConfig, PAPER)
