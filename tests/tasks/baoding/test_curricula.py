"""Baoding curricula: SDS reproduces the reference lineage; ablations strip its components."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from curriculum_rl import Curriculum
from curriculum_rl.curriculum.criteria import AnyOf, Never
from curriculum_rl.run_objects import to_container
from curriculum_rl.train.ppo import check_batch_shapes
from curriculum_rl_tasks.baoding import curricula
from curriculum_rl_tasks.baoding.params import PHASE_1, PHASE_2, STATIC
from tests.helpers import compose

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


# (stage number, reference score, threshold) with threshold_scale 0.9: floor(0.9 x score / 0.05)
# x 0.05; step 01's score is its evaluations' peak, step 30 reuses step 29's.
THRESHOLDS = [
    (1, 0.79, 0.70),
    (2, 0.91, 0.80),
    (3, 0.92, 0.80),
    (4, 0.93, 0.80),
    (5, 0.92, 0.80),
    (6, 0.99, 0.85),
    (7, 0.97, 0.85),
    (8, 1.00, 0.90),
    (9, 0.99, 0.85),
    (10, 1.00, 0.90),
    (11, 1.00, 0.90),
    (12, 0.99, 0.85),
    (13, 0.98, 0.85),
    (14, 0.98, 0.85),
    (15, 0.99, 0.85),
    (16, 0.98, 0.85),
    (17, 1.00, 0.90),
    (18, 0.96, 0.85),
    (19, 0.94, 0.80),
    (20, 0.96, 0.85),
    (21, 0.91, 0.80),
    (22, 0.67, 0.60),
    (23, 0.55, 0.45),
    (24, 0.52, 0.45),
    (25, 0.50, 0.45),
    (26, 0.46, 0.40),
    (27, 0.65, 0.55),
    (28, 0.62, 0.55),
    (29, 0.70, 0.60),
    (30, 0.70, 0.60),
    (31, 0.72, 0.60),
]


def test_promotion_thresholds_follow_the_reference_scores():
    stages = curricula.sds()
    assert isinstance(stages[-1].criterion, Never)
    scores = curricula.reference_scores()
    assert curricula.REFERENCE_STEPS[29][1] is None and scores[29][1] == scores[28][1]
    for (number, score, expected), stage, (frames, ref) in zip(
        THRESHOLDS, stages, scores, strict=False
    ):
        assert isinstance(stage.criterion, AnyOf), stage.name
        threshold, budget = stage.criterion.criteria
        assert (ref, threshold.threshold) == (score, expected), number
        assert budget.frames == int(frames)
        assert threshold.min_frames == min(1_000_000, int(0.5 * frames))
    hold = stages[0].criterion.criteria[0]
    assert (hold.threshold, hold.min_frames, hold.window) == (0.70, 1_000_000, 3)
    scaled = curricula.sds(threshold_scale=0.8)  # the rule, not the table: 0.8 x 0.79 -> 0.6
    assert scaled[0].criterion.criteria[0].threshold == 0.60


def test_step_01_score_is_the_peak_of_the_reference_evaluations():
    path = (
        Path(__file__).resolve().parents[3].parent
        / "shared/reference/sds-curves/01_rsi_static_evaluations.csv"
    )
    if not path.is_file():
        pytest.skip(f"the reference curves are not at {path}")
    with open(path, newline="") as f:
        solved = [float(r["inferred_solved_frac_(R-L)/1000"]) for r in csv.DictReader(f)]
    assert round(max(solved), 2) == curricula.REFERENCE_STEPS[0][1] == 0.79


def test_sds_drop_thresholds_follow_the_reference_configs():
    stages = curricula.sds()
    drops = [s.params.drop_threshold for s in stages]
    assert drops == [1.25] + [1.3] * 13 + [1.25] * 18  # 01, 02-14, 15-32
    assert stages[14].name == "15_targets_None"  # the first step in the P2 env


def test_late_minibatches_hold_whole_env_runs_as_sb3_contrib_did():
    cfg = compose(["task=baoding", "curriculum=sds"])
    cur = Curriculum(curricula.sds())
    base = to_container(cfg.algo)
    rows = []
    for i in range(len(cur.stages)):
        cur.index = i
        a = cur.algo_settings(base)
        rows.append((a["steps_per_env"], a["minibatch_size"], a["sequence_length"]))
        c = cfg.collector  # the trainer accepts it
        check_batch_shapes(a, int(c.num_envs), int(c.rollout_length))
    assert rows[:23] == [(128, 32, 32)] * 23
    assert rows[23:25] == [(4096, 1024, 1024)] * 2  # steps 24-25
    assert rows[25:29] == [(4096, 4096, 4096)] * 4  # steps 26-29
    assert rows[29] == (128, 2048, 128)  # step 30: 16 envs x 128 steps
    assert rows[30:] == [(4096, 4096, 4096)] * 2  # steps 31-32


def test_phase_1_sds_and_the_ablations():
    p1 = curricula.sds(phase=1)
    assert len(p1) == 7
    assert [s.params.period for s in p1] == [STATIC, 20.0, 10.0, 8.0, 7.0, 5.0, 5.0]
    assert [s.params.rsi_probability for s in p1] == [1.0, 0.9, 0.9, 0.9, 0.0, 0.0, 0.0]
    assert all(s.params.task == "ccw" for s in p1)
    assert p1[-1].name == "07_final" and p1[-1].params == PHASE_1
    assert isinstance(p1[-1].criterion, Never) and isinstance(p1[5].criterion, AnyOf)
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
