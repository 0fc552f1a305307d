"""The hand-pose scene: MyoSuite's ``hand_pose`` recipe on myo-sim's composed hand.

Scene facts (MyoSuite 3.0.0, ``core/model_recipes.py`` recipe ``hand_pose`` and
``myoHandPoseRandom-v0``):

* the composed myo-sim right hand (23 joints, 39 muscles), its root moved onto the legacy world
  frame; myo-sim's physics (no inertia floor, myo-sim joint ranges and thumb kinematics);
  :data:`curriculum_rl_tasks.myohand.hand_spec.COMPOSED` builds the same hand (fingertips
  within 2.1e-5 m at qpos0, joint ranges, damping, armature and muscle parameters equal);
* no contacts: the composed hand's skin capsules have ``conaffinity = 0`` and nothing else is
  within reach, so the colliders are switched off altogether (``collision="none"``), which also
  saves the broadphase (~15% of ``mj_step``);
* timestep 0.002 s (Euler, Newton solver, myo-sim's defaults), frame skip 10;
* five world target sites ``<tip>_target``, only for rendering: MyoSuite moves them to the
  fingertip positions of the target pose at every reset.
"""

from __future__ import annotations

from curriculum_rl_tasks.myohand import hand_spec
from curriculum_rl_tasks.myohand.free_hand_scene import FreeHandScene, compile_free_hand

TIMESTEP = 0.002


def compile_hand_pose(hand: hand_spec.HandOptions = hand_spec.COMPOSED) -> FreeHandScene:
    """The scene, compiled once per hand configuration (cached; envs share it read-only)."""
    return compile_free_hand(hand, TIMESTEP)
