"""Shared helpers for the Baoding tests."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from curriculum_rl_tasks.baoding.env import OBS_LAYOUT, BaodingEnv
from curriculum_rl_tasks.baoding.params import PHASE_1, BaodingEnvConfig
from curriculum_rl_tasks.baoding.scene import TARGET_CENTER
from tests.tasks.helpers import env_fixture

J = OBS_LAYOUT["joints"]
# Never-dropping balls, for checks that need whole episodes.
NO_DROP = dataclasses.replace(PHASE_1, drop_threshold=-1e9)

# ``make_env(n, params, seed=0, **config)``; closes the envs after the test.
make_env = env_fixture(BaodingEnv, BaodingEnvConfig, PHASE_1)


def target_local(env: BaodingEnv, obs: np.ndarray, i: int) -> np.ndarray:
    """The two targets of env ``i``'s observation in its current trapezium frame, ``[2, 3]``."""
    d = env.sim.datas[i]
    trap = env.scene.trapezium
    rot = d.xmat[trap].reshape(3, 3)
    world = np.stack([obs[i, J["target1_pos"]], obs[i, J["target2_pos"]]]).astype(np.float64)
    return (world - d.xpos[trap]) @ rot


def target_angle(local: np.ndarray, x_radius: float, y_radius: float) -> np.ndarray:
    """Ellipse angle(s) of target position(s) ``[..., 3]`` in the trapezium frame."""
    return np.arctan2(
        (local[..., 1] - TARGET_CENTER[1]) / y_radius, (local[..., 0] - TARGET_CENTER[0]) / x_radius
    )


def wrap(a: np.ndarray | float) -> np.ndarray:
    """Angle difference wrapped to (-pi, pi]."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi
