"""Physics pin: the mean episode length under uniform random actions.

With random muscle excitations the pen leaves the 7.5 cm ball around its start after ~20 control
steps. That number depends on everything physical -- hand placement and tilt, collision set,
contact softness, the pen's geometry and start -- so pinning it (fixed seeds) catches physics
changes. MyoSuite's ``myoHandPenTwirlRandom-v0`` gives 20.9 steps (mujoco 4.0.1); this env
~2% fewer (the remaining hand differences, see curriculum_rl_tasks.myohand.hand_spec).
"""

from __future__ import annotations

from curriculum_rl_tasks.pen.env import PenEnv
from curriculum_rl_tasks.pen.params import MYOSUITE, PenEnvConfig
from tests.tasks.helpers import mean_random_episode_length

MYOSUITE_MEAN_LENGTH = 20.9
# Measured with this file's seeds (mujoco 3.17, myo-sim 0.2.4); sd of one episode ~2.6 steps,
# so the standard error of the 240-episode mean is ~0.17.
PINNED_MEAN_LENGTH = 20.68
TOLERANCE = 0.5


def test_random_action_episode_length_is_pinned() -> None:
    env = PenEnv(16, MYOSUITE, PenEnvConfig(episode_steps=50), seed=0)
    mean = mean_random_episode_length(env, episodes=240)
    assert abs(mean - PINNED_MEAN_LENGTH) < TOLERANCE, mean
    assert abs(mean - MYOSUITE_MEAN_LENGTH) < 1.0, mean
