"""Hand pose (MyoSuite ``myoHandPoseRandom-v0``) on myo-sim's composed MyoHand, as a batched env.

Importing this package is cheap: nothing is compiled until an env is built; it registers the
gymnasium ids ``curriculum_rl/HandPose-v0`` (MyoSuite's task) and
``curriculum_rl/HandPoseHalfRange-v0`` (the paper's control task). The pieces live in

* :mod:`.params` -- :class:`HandPoseParams` (curriculum knobs), :class:`HandPoseEnvConfig`
  (run-wide options), the presets :data:`MYOSUITE` and :data:`PAPER`;
* :mod:`.scene` -- the MuJoCo scene;
* :mod:`.env` -- :class:`HandPoseEnv`.
"""

from __future__ import annotations

from curriculum_rl.gym_ids import register_gym_ids
from curriculum_rl_tasks import lazy_exports

# gymnasium.make("curriculum_rl/HandPose-v0") after importing this package (id -> variant).
GYM_IDS = {
    "curriculum_rl/HandPose-v0": "myosuite",
    "curriculum_rl/HandPoseHalfRange-v0": "paper",
}
register_gym_ids("hand_pose", GYM_IDS)

_EXPORTS = {
    "HandPoseParams": "params",
    "HandPoseEnvConfig": "params",
    "MYOSUITE": "params",
    "PAPER": "params",
    "HandPoseEnv": "env",
    "OBS_LAYOUT": "env",
}

__all__ = sorted([*_EXPORTS, "GYM_IDS"])

__getattr__ = lazy_exports(__name__, _EXPORTS)
