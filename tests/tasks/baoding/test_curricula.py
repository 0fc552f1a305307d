"""Baoding curricula: SDS reproduces the reference lineage; ablations strip its components."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from curriculum_rl import Curriculum
from curriculum_rl.curriculum.criteria import AnyOf, Never
from curriculum_rl_tasks.baoding import curricula
from curriculum_rl_tasks.baoding.params import PHASE_1, PHASE_2, STATIC

PI = math.pi


def test_sds_default_is_the_32_step_reference_lineage():
    stages = curricula.sds()
    assert len(stages) == 32
    periods = [s.params.period for s in stages]
    assert periods[0] == STATIC and stages[0].params.rsi_probability == 1.0
    assert periods[1:5] == [30.0, 25.0, 20.0, 15.0]
    assert all(s.params.rsi_probability == 0.9 for s in stages[2:5])
    assert periods[5:12] == [10.0, 9.0, 8.0, 7.0, 7.0, 6.0, 5.0]
    assert all(s.params.rsi_probability == 0.0 for s in stages[5:])
    assert periods[12:14] == [(4.5, 5.0), (4.5, 5.5)]
    assert (
        stages[14].params.overlap_probability == 0.9 and stages[14].params.init_angle_limit is None
    )
    limits = [s.params.init_angle_limit for s in stages[15:22]]
    assert limits == pytest.approx(
        [0.05 * PI, 0.1 * PI, 0.33 * PI, 0.5 * PI, 0.6 * PI, 0.8 * PI, 0.6 * PI]
    )
    assert periods[16:22] == [25.0, 20.0, 20.0, 20.0, 20.0, 20.0]
    full = stages[21].params  # step 22: full physics randomisation
    assert (full.ball_mass, full.ball_radius, full.ball_friction_delta) == (
        PHASE_2.ball_mass,
        PHASE_2.ball_radius,
        PHASE_2.ball_friction_delta,
    )
    assert [s.params.finger_noise for s in stages[22:27]] == [0.2, 0.1, 0.1, 0.1, 0.0]
    assert stages[25].params.period == (4.0, 6.0) and stages[25].params.task == "random"
    assert (
        stages[27].params.weight_pos_dist_1 == 10.0 and stages[30].params.weight_pos_dist_1 == 5.0
    )


def test_sds_carries_the_late_ppo_setting_changes():
    cur = Curriculum(curricula.sds())
    base = {
        "lr": 2.55673e-5,
        "clip_epsilon": 0.3,
        "entropy_coeff": 3.62109e-6,
        "steps_per_env": 128,
        "minibatch_size": 32,
        "critic_coeff": 0.835671,
    }

    def settings(step):
        cur.index = step - 1
        return cur.algo_settings(base)

    assert settings(21)["clip_epsilon"] == 0.3 and settings(22)["clip_epsilon"] == 0.2
    assert (settings(24)["steps_per_env"], settings(24)["minibatch_size"]) == (4096, 1024)
    assert settings(25)["entropy_coeff"] == 0.01
    assert (settings(26)["lr"], settings(26)["minibatch_size"]) == (2.5e-4, 4096)
    assert settings(27)["lr"] == 5e-5
    assert (settings(30)["lr"], settings(30)["steps_per_env"]) == (2e-5, 128)
    s31 = settings(31)
    assert (s31["clip_epsilon"], s31["critic_coeff"], s31["steps_per_env"]) == (0.3, 1.0, 4096)


def test_promotion_thresholds_follow_the_reference_scores():
    stages = curricula.sds()
    assert isinstance(stages[-1].criterion, Never)
    for stage, (frames, score) in zip(stages[:-1], curricula.REFERENCE_STEPS, strict=False):
        assert isinstance(stage.criterion, AnyOf)
        threshold, budget = stage.criterion.criteria
        assert budget.frames == int(frames)
        if score is not None:
            assert threshold.threshold <= 0.9 * score + 1e-9
            assert threshold.threshold > 0.9 * score - 0.05


def test_phase_1_sds_and_the_ablations():
    p1 = curricula.sds(phase=1)
    assert [s.params.period for s in p1] == [STATIC, 20.0, 10.0, 8.0, 7.0, 5.0]
    assert p1[-1].params == PHASE_1
    assert [s.params for s in curricula.none(phase=1)] == [PHASE_1]
    assert curricula.none()[0].params == PHASE_2
    loc = curricula.location_only(phase=1)
    assert [(s.params.period, s.params.rsi_probability) for s in loc] == [(5.0, 0.9), (5.0, 0.0)]
    speed = curricula.speed_only(phase=1)
    assert [s.params.period for s in speed] == [20.0, 10.0, 8.0, 7.0, 5.0]
    assert all(s.params.rsi_probability == 0.0 for s in speed)
    for ablation in (curricula.location_only(), curricula.speed_only()):
        assert ablation[0].params.period != STATIC  # no static hold
        assert ablation[-1].params.period == PHASE_2.period
        assert ablation[-1].params.init_angle_limit is None


def test_gymnasium_ids_make_phase_1_and_2_envs():
    import curriculum_rl_tasks.baoding  # noqa: F401  (registers the ids)

    for env_id, task in (
        ("curriculum_rl/BaodingP1-v0", "ccw"),
        ("curriculum_rl/BaodingP2-v0", "random"),
    ):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=0)
        assert obs.shape == (86,) and env.action_space.shape == (39,)
        assert env.unwrapped.batched._pending.task == task
        obs, reward, terminated, truncated, info = env.step(np.zeros(39, np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward)
        env.close()
