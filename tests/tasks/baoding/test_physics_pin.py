"""Physics pin: the mean episode length under uniform random actions.

With random actions the balls roll off the palm after ~18 control steps. That number depends on
everything physical -- hand placement and tilt, collision set, contact softness, masses, ball
start -- so pinning it (fixed seeds, 400 episodes) catches physics changes. MyoSuite's own env
(``myoChallengeBaodingP1-v1``, drop threshold 1.25 m) gives 17.7 steps; the legacy XML run in
this env's protocol gives 17.72 +- 0.09 (300 episodes).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from curriculum_rl_tasks.baoding.env import BaodingEnv
from curriculum_rl_tasks.baoding.params import PHASE_1

MYOSUITE_P1_MEAN_LENGTH = 17.7
# Measured with this file's seeds (mujoco 3.17, myo-sim 0.2.4); sd of one episode ~2.4 steps,
# so the standard error of the 400-episode mean is ~0.12.
PINNED_MEAN_LENGTH = 17.83
TOLERANCE = 0.35


def mean_random_episode_length(episodes: int = 400, num_envs: int = 16) -> float:
    params = dataclasses.replace(PHASE_1, drop_threshold=1.25)  # MyoSuite's P1 threshold
    env = BaodingEnv(num_envs, params, seed=0)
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
    assert abs(mean - MYOSUITE_P1_MEAN_LENGTH) < 0.5, mean
