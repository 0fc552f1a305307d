"""Physics pin: the mean episode length under uniform random actions (MyoSuite's P1 task).

With random muscle excitations the die falls off the hand (more than 20 cm from the goal) after
~31 control steps. That number depends on everything physical -- hand placement and tilt,
collision set, contact softness, the die's geometry, mass and start -- so pinning it (fixed
seeds) catches physics changes. MyoSuite's ``myoChallengeDieReorientP1-v0`` gives 31.0 steps.
"""

from __future__ import annotations

from curriculum_rl_tasks.reorient.env import ReorientEnv
from curriculum_rl_tasks.reorient.params import MYOSUITE_P1
from tests.tasks.helpers import mean_random_episode_length

MYOSUITE_P1_MEAN_LENGTH = 31.0
# Measured with this file's seeds (mujoco 3.17, myo-sim 0.2.4); sd of one episode ~6.4 steps,
# so the standard error of the 240-episode mean is ~0.4.
PINNED_MEAN_LENGTH = 31.12
TOLERANCE = 1.0


def test_random_action_episode_length_is_pinned() -> None:
    mean = mean_random_episode_length(ReorientEnv(16, MYOSUITE_P1, seed=0), episodes=240)
    assert abs(mean - PINNED_MEAN_LENGTH) < TOLERANCE, mean
    assert abs(mean - MYOSUITE_P1_MEAN_LENGTH) < 1.5, mean
