"""The hand-reach scene: MyoSuite's ``hand_pose`` recipe on myo-sim's composed hand.

The same model as the hand-pose task (MyoSuite builds both from that recipe): the composed myo-sim
hand in the legacy world frame (:data:`curriculum_rl_tasks.myohand.hand_spec.COMPOSED`), no
contacts, timestep 0.002 s, frame skip 10, five world target sites ``<tip>_target`` (rendering
only; the env keeps the targets in its own arrays). The placement matters here, since the target
boxes are world coordinates: with it the open hand's fingertips lie 0.146-0.259 m (norm over the
five tips) from uniform box targets, as in MyoSuite (its comment: 0.14-0.29 m).
"""

from __future__ import annotations

from curriculum_rl_tasks.myohand import hand_spec
from curriculum_rl_tasks.myohand.free_hand_scene import FreeHandScene, compile_free_hand

TIMESTEP = 0.002


def compile_hand_reach(hand: hand_spec.HandOptions = hand_spec.COMPOSED) -> FreeHandScene:
    """The scene, compiled once per hand configuration (cached; envs share it read-only)."""
    return compile_free_hand(hand, TIMESTEP)
