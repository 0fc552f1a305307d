"""Table 1 presets and parameter validation."""

from __future__ import annotations

import dataclasses
import math

import pytest

from curriculum_rl_tasks.baoding.params import (
    NOMINAL_BALL_FRICTION,
    PHASE_1,
    PHASE_2,
    STATIC,
    BaodingEnvConfig,
    BaodingParams,
    period_range,
)


def friction_range(p: BaodingParams, k: int) -> tuple[float, float]:
    nominal, delta = NOMINAL_BALL_FRICTION[k], p.ball_friction_delta[k]
    return nominal - delta, nominal + delta


# Table 1 of the paper, in its units (cm for lengths): (phase I, phase II).
TABLE_1 = {
    # Phase II: 1.25, the official P2 env's default, which the reference code used (Table 1 says
    # 1.3; see fidelity-audit F3).
    "drop threshold (m)": ((1.3, 1.3), (1.25, 1.25), lambda p: (p.drop_threshold,) * 2),
    "target threshold eps (cm)": ((1.5, 1.5), lambda p: (100 * p.success_radius,) * 2),
    "radius x (cm)": ((2.5, 2.5), (2.0, 3.0), lambda p: tuple(100 * v for v in p.x_radius)),
    "radius y (cm)": ((2.8, 2.8), (2.2, 3.2), lambda p: tuple(100 * v for v in p.y_radius)),
    "ball mass (kg)": ((0.043, 0.043), (0.030, 0.300), lambda p: p.ball_mass),
    "ball size (cm)": ((2.2, 2.2), (1.8, 2.4), lambda p: tuple(100 * v for v in p.ball_radius)),
    "friction 1": ((1.0, 1.0), (0.8, 1.2), lambda p: friction_range(p, 0)),
    "friction 2": ((0.005, 0.005), (0.004, 0.006), lambda p: friction_range(p, 1)),
    "friction 3": ((0.0001, 0.0001), (0.00008, 0.00012), lambda p: friction_range(p, 2)),
    "rotation period (s)": ((5.0, 5.0), (4.0, 6.0), lambda p: period_range(p.period)),
}


@pytest.mark.parametrize("row", sorted(TABLE_1))
def test_table_1(row: str) -> None:
    values = TABLE_1[row]
    get = values[-1]
    phase1, phase2 = (values[0], values[0]) if len(values) == 2 else values[:2]
    assert get(PHASE_1) == pytest.approx(phase1, rel=1e-9, abs=1e-12)
    assert get(PHASE_2) == pytest.approx(phase2, rel=1e-9, abs=1e-12)


def test_table_1_tasks_and_episode() -> None:
    assert PHASE_1.task == "ccw"
    assert PHASE_2.task == "random"  # CCW, CW and hold
    assert BaodingEnvConfig().episode_steps == 200
    # Phase I starts the targets on the balls; phase II anywhere on the ellipse.
    assert PHASE_1.init_angle_limit == 0.0 and PHASE_1.rsi_probability == 0.0
    assert PHASE_2.init_angle_limit is None


def test_paper_reward_weights() -> None:
    p = BaodingParams()
    assert (p.weight_pos_dist_1, p.weight_pos_dist_2) == (1.0, 1.0)
    assert (p.weight_alive, p.weight_solved, p.weight_act_reg) == (1.0, 5.0, 0.0)


def test_static_period_and_ranges() -> None:
    assert period_range(STATIC) == (math.inf, math.inf)
    assert period_range((4, 6)) == (4.0, 6.0)
    BaodingParams(period=STATIC, task="ccw")  # the SDS "static" stage is valid


@pytest.mark.parametrize(
    "change",
    [
        {"task": "spin"},
        {"rsi_probability": 1.5},
        {"period": 0.0},
        {"period": (6.0, 4.0)},
        {"x_radius": (0.03, 0.02)},
        {"ball_radius": (0.0, 0.02)},
        {"ball_friction_delta": (2.0, 0.0, 0.0)},
        {"init_angle_limit": -0.1},
    ],
)
def test_invalid_params_raise(change: dict) -> None:
    with pytest.raises(ValueError):
        dataclasses.replace(PHASE_1, **change)


@pytest.mark.parametrize(
    "change", [{"observation": "pixels"}, {"action_mapping": "tanh"}, {"physics_threads": 0}]
)
def test_invalid_env_config_raises(change: dict) -> None:
    with pytest.raises(ValueError):
        BaodingEnvConfig(**change)


def test_params_hashable() -> None:
    assert hash(PHASE_2) == hash(dataclasses.replace(PHASE_2))


def test_env_config_merges_like_the_cli() -> None:
    from omegaconf import OmegaConf

    base = OmegaConf.structured(BaodingEnvConfig)
    cfg = OmegaConf.to_object(
        OmegaConf.merge(
            base, {"observation": "proprio", "hand_skin_solimp": [0.9, 0.95, 0.001, 0.5, 2]}
        )
    )
    assert cfg.observation == "proprio"
    assert cfg.hand.skin_solimp == (0.9, 0.95, 0.001, 0.5, 2.0)
    hash(cfg.hand)  # hashable: the compiled scene is cached per hand build
    with pytest.raises(ValueError):
        BaodingEnvConfig(hand_collision="fingers")
