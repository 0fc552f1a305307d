"""Hand reach (MyoSuite ``myoHandReachRandom-v0``) on myo-sim's composed MyoHand, as a batched env.

Importing this package is cheap: nothing is compiled until an env is built; it registers the
gymnasium id ``curriculum_rl/HandReach-v0``. The pieces live in

* :mod:`.params` -- :class:`HandReachParams` (curriculum knobs), :class:`HandReachEnvConfig`
  (run-wide options), the preset :data:`MYOSUITE`, the target boxes;
* :mod:`.scene` -- the MuJoCo scene (shared with the hand-pose task);
* :mod:`.env` -- :class:`HandReachEnv`.
"""

from __future__ import annotations

from curriculum_rl.gym_ids import register_gym_ids
from curriculum_rl_tasks import lazy_exports

# gymnasium.make("curriculum_rl/HandReach-v0") after importing this package (id -> variant).
GYM_IDS = {"curriculum_rl/HandReach-v0": "myosuite"}
register_gym_ids("hand_reach", GYM_IDS)

_EXPORTS = {
    "HandReachParams": "params",
    "HandReachEnvConfig": "params",
    "MYOSUITE": "params",
    "TARGET_BOXES": "params",
    "HandReachEnv": "env",
    "OBS_LAYOUT": "env",
}

__all__ = sorted([*_EXPORTS, "GYM_IDS"])

__getattr__ = lazy_exports(__name__, _EXPORTS)
