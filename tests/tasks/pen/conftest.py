"""Shared helpers for the pen-twirl tests."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from curriculum_rl_tasks.pen.env import OBS_LAYOUT, PenEnv
from curriculum_rl_tasks.pen.params import PAPER, PenEnvConfig

J = OBS_LAYOUT["joints"]
# A pen that never counts as dropped, for checks that need whole episodes.
NO_DROP = dataclasses.replace(PAPER, drop_threshold=1e9)
# Start on the goal (the SDS hold).
HOLD = dataclasses.replace(PAPER, rsi_probability=1.0, rsi_distance=(0.0, 0.0))


@pytest.fixture
def make_env():
    """``make_env(n, params, seed=0, **config)``; closes the envs after the test."""
    envs = []

    def make(n: int = 2, params=PAPER, seed: int = 0, **config) -> PenEnv:  # noqa: ANN001
        env = PenEnv(n, params, PenEnvConfig(**config), seed=seed)
        envs.append(env)
        return env

    yield make
    for env in envs:
        env.close()


def random_actions(n: int, seed: int = 0):  # noqa: ANN201
    rng = np.random.default_rng(seed)
    while True:
        yield rng.uniform(-1.0, 1.0, (n, 39))
