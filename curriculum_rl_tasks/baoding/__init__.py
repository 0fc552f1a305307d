"""Baoding balls (MyoChallenge 2022) on myo-sim's MyoHand, as a batched environment.

Importing this package is cheap: nothing is compiled until an env is built; it registers the
gymnasium ids ``curriculum_rl/BaodingP1-v0`` and ``curriculum_rl/BaodingP2-v0``. The pieces live in

* :mod:`.params` -- :class:`BaodingParams` (curriculum knobs), :class:`BaodingEnvConfig`
  (run-wide options), the Table 1 presets :data:`PHASE_1` / :data:`PHASE_2`;
* :mod:`.scene` -- the MuJoCo scene and consistent per-env ball randomisation;
* :mod:`.env` -- :class:`BaodingEnv`.
"""

from __future__ import annotations

from curriculum_rl.gym_ids import register_gym_ids
from curriculum_rl_tasks import lazy_exports

# gymnasium.make("curriculum_rl/BaodingP1-v0") after importing this package.
GYM_IDS = {
    "curriculum_rl/BaodingP1-v0": "P1",
    "curriculum_rl/BaodingP2-v0": "P2",
}
register_gym_ids("baoding", GYM_IDS)

_EXPORTS = {
    "BaodingParams": "params",
    "BaodingEnvConfig": "params",
    "PHASE_1": "params",
    "PHASE_2": "params",
    "CONDITION_NAMES": "params",
    "BaodingEnv": "env",
    "OBS_LAYOUT": "env",
}

__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports(__name__, _EXPORTS)
