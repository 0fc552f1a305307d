"""Physics pin: the mean episode length under uniform random actions.

With random muscle excitations the pen leaves the 7.5 cm ball around its start after ~20 control
steps. That number depends on everything physical -- hand placement and tilt, collision set,
contact softness, the pen's geometry and start -- so pinning it (fixed seeds) catches physics
changes. MyoSuite's ``myoHandPenTwirlRandom-v0`` gives 20.9 steps (mujoco 4.0.1); this env
~2% fewer (the remaining hand differences, see curriculum_rl_tasks.myohand).
"""

from __future__ import annotations

import numpy as np

from curriculum_rl_tasks.pen.env import PenEnv
from curriculum_rl_tasks.pen.params import MYOSUITE, PenEnvConfig

MYOSUITE_MEAN_LENGTH = 20.9
# Measured with this file's seeds (mujoco 3.17, myo-sim 0.2.4); sd of one episode ~2.6 steps,
# so the standard error of the 240-episode mean is ~0.17.
PINNED_MEAN_LENGTH = 20.68
TOLERANCE = 0.5


def mean_random_episode_length(episodes: int = 240, num_envs: int = 16) -> float:
    env = PenEnv(num_envs, MYOSUITE, PenEnvConfig(episode_steps=50), seed=0)
    rng = np.random.default_rng(1234)
    lengths: list[float] = []
    env.reset()
    while len(lengths) < episodes:
        result = env.step(rng.uniform(-1.0, 1.0, (num_envs, 39)))
        done = result.terminated | result.truncated
        if done.any():
            lengths.extend(result.episode["episode_length"][done].tolist())
            env.reset(done)
    env.close()
    return float(np.mean(lengths[:episodes]))


def test_random_action_episode_length_is_pinned() -> None:
    mean = mean_random_episode_length()
    assert abs(mean - PINNED_MEAN_LENGTH) < TOLERANCE, mean
    assert abs(mean - MYOSUITE_MEAN_LENGTH) < 1.0, mean
