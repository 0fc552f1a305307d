"""Shared helpers for the hand-reach tests."""

from __future__ import annotations

import numpy as np
import pytest

from curriculum_rl_tasks.hand_reach.env import OBS_LAYOUT, HandReachEnv
from curriculum_rl_tasks.hand_reach.params import MYOSUITE, HandReachEnvConfig

J = OBS_LAYOUT["joints"]


@pytest.fixture
def make_env():
    """``make_env(n, params, seed=0, **config)``; closes the envs after the test."""
    envs = []

    def make(n: int = 2, params=MYOSUITE, seed: int = 0, **config) -> HandReachEnv:  # noqa: ANN001
        env = HandReachEnv(n, params, HandReachEnvConfig(**config), seed=seed)
        envs.append(env)
        return env

    yield make
    for env in envs:
        env.close()


def random_actions(n: int, seed: int = 0):  # noqa: ANN201
    rng = np.random.default_rng(seed)
    while True:
        yield rng.uniform(-1.0, 1.0, (n, 39))
