"""Die reorientation (MyoChallenge 2022) on myo-sim's MyoHand, as a batched environment.

Importing this package is cheap: nothing is compiled until an env is built; it registers the
gymnasium ids ``curriculum_rl/Reorient-v0`` (the paper's task), ``curriculum_rl/ReorientP1-v0``
and ``curriculum_rl/ReorientP2-v0`` (MyoSuite's challenge phases). The pieces live in

* :mod:`.params` -- :class:`ReorientParams` (curriculum knobs), :class:`ReorientEnvConfig`
  (run-wide options), the presets :data:`PAPER`, :data:`MYOSUITE_P1`, :data:`MYOSUITE_P2`;
* :mod:`.scene` -- the MuJoCo scene and consistent per-env die randomisation;
* :mod:`.env` -- :class:`ReorientEnv`.
"""

from __future__ import annotations

from curriculum_rl.gym_ids import register_gym_ids
from curriculum_rl_tasks import lazy_exports

# gymnasium.make("curriculum_rl/Reorient-v0") after importing this package (id -> variant).
GYM_IDS = {
    "curriculum_rl/Reorient-v0": "paper",
    "curriculum_rl/ReorientP1-v0": "P1",
    "curriculum_rl/ReorientP2-v0": "P2",
}
register_gym_ids("reorient", GYM_IDS)

_EXPORTS = {
    "ReorientParams": "params",
    "ReorientEnvConfig": "params",
    "PAPER": "params",
    "MYOSUITE_P1": "params",
    "MYOSUITE_P2": "params",
    "ReorientEnv": "env",
    "OBS_LAYOUT": "env",
}

__all__ = sorted([*_EXPORTS, "GYM_IDS"])

__getattr__ = lazy_exports(__name__, _EXPORTS)
