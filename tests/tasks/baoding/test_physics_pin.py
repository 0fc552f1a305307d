"""Physics pin: the mean episode length under uniform random actions.

With random actions the balls roll off the palm after ~18 control steps. That number depends on
everything physical -- hand placement and tilt, collision set, contact softness, masses, ball
start -- so pinning it (fixed seeds, 400 episodes) catches physics changes. MyoSuite's own env
(``myoChallengeBaodingP1-v1``, drop threshold 1.25 m) gives 17.7 steps; the legacy XML run in
this env's protocol gives 17.72 +- 0.09 (300 episodes).
"""

from __future__ import annotations

import dataclasses

from curriculum_rl_tasks.baoding.env import BaodingEnv
from curriculum_rl_tasks.baoding.params import PHASE_1
from tests.tasks.helpers import mean_random_episode_length

MYOSUITE_P1_MEAN_LENGTH = 17.7
# Measured with this file's seeds (mujoco 3.17, myo-sim 0.2.4); sd of one episode ~2.4 steps,
# so the standard error of the 400-episode mean is ~0.12.
PINNED_MEAN_LENGTH = 17.83
TOLERANCE = 0.35


def test_random_action_episode_length_is_pinned() -> None:
    params = dataclasses.replace(PHASE_1, drop_threshold=1.25)  # MyoSuite's P1 threshold
    mean = mean_random_episode_length(BaodingEnv(16, params, seed=0), episodes=400)
    assert abs(mean - PINNED_MEAN_LENGTH) < TOLERANCE, mean
    assert abs(mean - MYOSUITE_P1_MEAN_LENGTH) < 0.5, mean
