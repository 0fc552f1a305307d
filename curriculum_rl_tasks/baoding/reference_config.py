"""The reference's per-step env kwargs (``config.json`` of each curriculum step) as params.

The authors' custom Baoding envs took their curriculum knobs as keyword arguments, stored per
step in ``config.json`` (``../shared/reference/sds-reference.md`` §1b): steps 01-14 ran the P1
custom env (RSI), steps 15-32 the P2 custom env (target start limits, ball randomisation).
:func:`params_from_reference_config` maps such a dict onto :class:`BaodingParams`, so a
published checkpoint can be evaluated on exactly the task it was trained for.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from curriculum_rl_tasks.baoding.params import (
    NOMINAL_BALL_MASS,
    NOMINAL_BALL_RADIUS,
    STATIC,
    BaodingParams,
)

# Periods this long are the reference's way of keeping the targets still (1e100 s).
_STATIC_PERIOD = 1e30
_REWARD_KEYS = ("pos_dist_1", "pos_dist_2", "alive", "solved", "act_reg")
_UNUSED_REWARD_KEYS = ("done", "sparse")
_P2_KEYS = (
    "limit_init_angle",
    "overlap_probability",
    "obj_size_range",
    "obj_mass_range",
    "obj_friction_change",
    "task_choice",
)
_KNOWN = {
    "weighted_reward_keys",
    "enable_rsi",
    "rsi_probability",
    "goal_time_period",
    "goal_xrange",
    "goal_yrange",
    "drop_th",
    "task",
    "task_choice",
    "limit_init_angle",
    "overlap_probability",
    "obj_size_range",
    "obj_mass_range",
    "obj_friction_change",
    "noise_fingers",
    "noise_palm",
    "noise_abduction",
}


def params_from_reference_config(config: Mapping[str, Any]) -> BaodingParams:
    """:class:`BaodingParams` of a reference step's env kwargs (raises ``ValueError`` on keys it
    does not know or values it cannot express)."""
    unknown = sorted(set(config) - _KNOWN)
    if unknown:
        raise ValueError(f"unknown reference env kwargs {unknown}; known: {sorted(_KNOWN)}")
    for key in ("noise_palm", "noise_abduction"):
        if config.get(key):
            raise ValueError(f"{key} != 0 is not covered (no lineage step used it)")
    weights = dict(config.get("weighted_reward_keys") or {})
    if any(weights.get(k) for k in _UNUSED_REWARD_KEYS):
        raise ValueError(f"reward terms {_UNUSED_REWARD_KEYS} with a weight are not covered")
    rsi = bool(config.get("enable_rsi", False))
    # The P2 custom env (steps 15-32) starts the targets anywhere unless limited; the P1 one at
    # 3pi/4 (plus the RSI phase).
    p2_env = any(k in config for k in _P2_KEYS)
    limit = config.get("limit_init_angle", None if p2_env else 0.0)
    kwargs: dict[str, Any] = {
        "period": _period(config.get("goal_time_period", (5.0, 5.0))),
        "task": _task(config.get("task", config.get("task_choice"))),
        "rsi_probability": float(config.get("rsi_probability", 1.0)) if rsi else 0.0,
        "init_angle_limit": None if limit is False or limit is None else float(limit),
        "overlap_probability": float(config.get("overlap_probability", 0.0)),
        "x_radius": _range(config.get("goal_xrange", (0.025, 0.025))),
        "y_radius": _range(config.get("goal_yrange", (0.028, 0.028))),
        "ball_mass": _range(config.get("obj_mass_range", (NOMINAL_BALL_MASS,) * 2)),
        "ball_radius": _range(config.get("obj_size_range", (NOMINAL_BALL_RADIUS,) * 2)),
        "ball_friction_delta": tuple(
            float(v) for v in config.get("obj_friction_change", (0.0, 0.0, 0.0))
        ),
        "finger_noise": float(config.get("noise_fingers", 0.0)),
        "drop_threshold": float(config.get("drop_th", 1.25)),
    }
    for key in _REWARD_KEYS:
        if key in weights:
            kwargs[f"weight_{key}"] = float(weights[key])
    return BaodingParams(**kwargs)


def _range(value: Any) -> tuple[float, float]:
    lo, hi = value
    return float(lo), float(hi)


def _period(value: Any) -> float | tuple[float, float]:
    lo, hi = _range(value)
    if lo >= _STATIC_PERIOD:
        return STATIC
    return lo if math.isclose(lo, hi) else (lo, hi)


def _task(value: Any) -> str:
    if value is None:
        return "ccw"  # the custom P1 env's default task (WHICH_TASK = CCW)
    name = str(value).lower()
    aliases = {"baoding_ccw": "ccw", "baoding_cw": "cw"}
    return aliases.get(name, name)
