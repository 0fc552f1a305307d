"""The reference's per-step env kwargs map onto BaodingParams."""

from __future__ import annotations

import json
import math

import pytest

from curriculum_rl_tasks.baoding import curricula
from curriculum_rl_tasks.baoding.params import STATIC
from curriculum_rl_tasks.baoding.reference_config import params_from_reference_config

STEP_01 = {
    "weighted_reward_keys": {"pos_dist_1": 1, "pos_dist_2": 1, "act_reg": 0, "alive": 1,
                             "solved": 5, "done": 0, "sparse": 0},
    "enable_rsi": True,
    "goal_time_period": [1e100, 1e100],
    "goal_xrange": [0.025, 0.025],
    "goal_yrange": [0.028, 0.028],
}  # fmt: skip


def test_step_01_config_is_the_sds_first_stage():
    assert params_from_reference_config(STEP_01) == curricula.sds()[0].params


def test_the_published_step_01_config_reads(tmp_path):
    from tests.helpers import reference_policy_dir

    config = json.loads((reference_policy_dir() / "config.json").read_text())
    assert params_from_reference_config(config) == params_from_reference_config(STEP_01)


def test_p1_and_p2_custom_env_kwargs():
    p1 = params_from_reference_config(
        {**STEP_01, "goal_time_period": [30, 30], "rsi_probability": 0.95, "task": "random",
         "drop_th": 1.3}
    )  # fmt: skip
    assert (p1.period, p1.task, p1.rsi_probability, p1.drop_threshold) == (
        30.0,
        "random",
        0.95,
        1.3,
    )
    no_rsi = params_from_reference_config({"goal_time_period": [10, 10], "drop_th": 1.3})
    assert no_rsi.rsi_probability == 0.0 and no_rsi.init_angle_limit == 0.0
    p2 = params_from_reference_config(
        {"goal_time_period": [4, 6], "task_choice": "random", "limit_init_angle": False,
         "obj_mass_range": [0.03, 0.3], "obj_size_range": [0.018, 0.024],
         "obj_friction_change": [0.2, 0.001, 2e-5], "noise_fingers": 0.1,
         "weighted_reward_keys": {"pos_dist_1": 10, "pos_dist_2": 10, "solved": 5, "alive": 1}}
    )  # fmt: skip
    assert p2.period == (4.0, 6.0) and p2.init_angle_limit is None and p2.drop_threshold == 1.25
    assert p2.ball_mass == (0.03, 0.3) and p2.finger_noise == 0.1 and p2.weight_pos_dist_1 == 10
    limited = params_from_reference_config({"limit_init_angle": 0.6 * math.pi})
    assert limited.init_angle_limit == pytest.approx(0.6 * math.pi) and limited.period == 5.0
    assert params_from_reference_config({"goal_time_period": [1e100, 1e100]}).period == STATIC


def test_unknown_or_uncovered_kwargs_are_refused():
    with pytest.raises(ValueError, match="unknown reference env kwargs \\['goal_speed'\\]"):
        params_from_reference_config({"goal_speed": 1})
    with pytest.raises(ValueError, match="noise_palm"):
        params_from_reference_config({"noise_palm": 0.1})
    with pytest.raises(ValueError, match="done"):
        params_from_reference_config({"weighted_reward_keys": {"done": 1}})
