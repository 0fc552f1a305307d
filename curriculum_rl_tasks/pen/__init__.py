"""Pen twirl (MyoSuite's ``myoHandPenTwirlRandom``) on myo-sim's MyoHand, as a batched environment.

Importing this package is cheap: nothing is compiled until an env is built; it registers the
gymnasium ids ``curriculum_rl/Pen-v0`` (the paper's task) and ``curriculum_rl/PenMyoSuite-v0``
(MyoSuite's reward; for its 50-step horizon pass ``env_config={"episode_steps": 50}`` to
``gymnasium.make``). The pieces live in

* :mod:`.params` -- :class:`PenParams` (curriculum knobs), :class:`PenEnvConfig` (run-wide
  options), the presets :data:`PAPER` and :data:`MYOSUITE`;
* :mod:`.scene` -- the MuJoCo scene;
* :mod:`.env` -- :class:`PenEnv`.
"""

from __future__ import annotations

from curriculum_rl.gym_ids import register_gym_ids
from curriculum_rl_tasks import lazy_exports

# gymnasium.make("curriculum_rl/Pen-v0") after importing this package (id -> variant).
GYM_IDS = {
    "curriculum_rl/Pen-v0": "paper",
    "curriculum_rl/PenMyoSuite-v0": "myosuite",
}
register_gym_ids("pen", GYM_IDS)

_EXPORTS = {
    "PenParams": "params",
    "PenEnvConfig": "params",
    "PAPER": "params",
    "MYOSUITE": "params",
    "PenEnv": "env",
    "OBS_LAYOUT": "env",
}

__all__ = sorted([*_EXPORTS, "GYM_IDS"])

__getattr__ = lazy_exports(__name__, _EXPORTS)
