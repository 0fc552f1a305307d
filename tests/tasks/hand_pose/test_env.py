"""HandPoseEnv semantics: layout, target/start sampling, reward, termination, metrics, seeding."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from curriculum_rl.envs.mujoco_batch import muscle_ctrl
from curriculum_rl_tasks.hand_pose.env import OBS_LAYOUT, TARGET_POOL
from curriculum_rl_tasks.hand_pose.params import ASL_HIGH, ASL_LOW, MYOSUITE, PAPER
from tests.tasks import helpers

from .conftest import J

DT = 0.02
LO, HI = np.array(ASL_LOW), np.array(ASL_HIGH)


def test_protocol(make_env) -> None:
    env = helpers.check_protocol(make_env, 108, 100, DT, ("pose_error", "effort"))
    assert env.scene.model.opt.timestep == 0.002


def _check_layout(env, obs: np.ndarray, i: int) -> None:  # noqa: ANN001
    """Every slice of env ``i``'s observation against an independent read of its MjData."""
    d = env.sim.datas[i]
    o = obs[i].astype(np.float64)
    tol = dict(abs=2e-6, rel=1e-6)
    assert o[J["hand_qpos"]] == pytest.approx(d.qpos, **tol)
    assert o[J["hand_qvel_dt"]] == pytest.approx(d.qvel * DT, **tol)
    assert o[J["pose_err"]] == pytest.approx(env.target[i] - d.qpos, **tol)
    assert o[J["act"]] == pytest.approx(d.act, **tol)


def test_observation_layout(make_env) -> None:
    assert [(k, s.start, s.stop) for k, s in J.items()] == [
        ("hand_qpos", 0, 23), ("hand_qvel_dt", 23, 46), ("pose_err", 46, 69), ("act", 69, 108),
    ]  # fmt: skip
    first, obs = helpers.check_observation_rows(make_env(2), _check_layout, 4)
    assert not first[:, J["hand_qvel_dt"]].any() and not first[:, J["act"]].any()
    assert obs[:, J["act"]].min() > 0.0 and np.abs(obs[:, J["hand_qvel_dt"]]).max() > 0.0


def test_proprio_variant(make_env) -> None:
    env, obs = helpers.proprio_observation(make_env)
    layout = OBS_LAYOUT["proprio"]
    assert env.observation_size == 202 and layout["act"] == slice(163, 202)
    d = helpers.check_muscle_state(env, obs, 1)
    assert obs[1, layout["pose_err"]] == pytest.approx(env.target[1] - d.qpos, abs=2e-6)


def test_stepping_is_plain_mj_step(make_env) -> None:
    """The split control step (mj_step2, mj_step x 9, mj_step1) equals mj_step(m, d, 10)."""
    env = make_env(2, seed=5)
    env.reset()
    m = env.sim.models[0]
    ref = mujoco.MjData(m)
    ref.qpos[:] = env.sim.datas[0].qpos
    actions = helpers.random_actions(2)
    for _ in range(20):
        a = next(actions)
        env.step(a)
        ref.ctrl[:] = muscle_ctrl(a[0])
        mujoco.mj_step(m, ref, 10)
    d = env.sim.datas[0]
    assert np.array_equal(d.qpos, ref.qpos) and np.array_equal(d.qvel, ref.qvel)
    assert np.array_equal(d.act, ref.act) and d.time == ref.time


def test_action_mappings(make_env) -> None:
    helpers.check_action_mappings(make_env)


def test_myosuite_sampling(make_env) -> None:
    env = make_env(32)
    obs = env.reset().astype(np.float64)
    lo, hi = env.scene.jnt_range.T
    start = obs[:, J["hand_qpos"]]
    assert np.array_equal(env.start_qpos, env.init_qpos)  # init_distance 1: no SDS blend
    assert ((start >= lo - 1e-6) & (start <= hi + 1e-6)).all()
    assert (np.ptp(start, axis=0) > 0.6 * (hi - lo)).all()  # spread over the full ranges
    target = env.target
    assert ((target >= LO - 1e-12) & (target <= HI + 1e-12)).all()
    spread = np.ptp(target, axis=0)
    assert (spread[HI > LO] > 0.6 * (HI - LO)[HI > LO]).all()
    assert not target[:, [0, 1, 2, 12]].any()  # joints the ASL poses never move
    assert obs[:, J["pose_err"]] == pytest.approx(target - start, abs=2e-6)


def test_paper_variant_is_half_range_around_rest(make_env) -> None:
    env = make_env(32, PAPER)
    obs = env.reset().astype(np.float64)
    assert not obs[:, J["hand_qpos"]].any()  # the hand starts at rest (qpos0)
    t = env.target
    assert ((t >= 0.5 * LO - 1e-12) & (t <= 0.5 * HI + 1e-12)).all()
    moving = HI > LO
    assert (np.ptp(t, axis=0)[moving] > 0.3 * (HI - LO)[moving]).all()


@pytest.mark.parametrize("start", ["random", "rest"])
def test_target_distance_is_measured_from_the_start(make_env, start: str) -> None:
    d = 0.3
    env = make_env(16, dataclasses.replace(MYOSUITE, target_distance=d, start=start))
    env.reset()
    full = env.start_qpos + (env.target - env.start_qpos) / d  # the full-range draw
    assert ((full >= LO - 1e-9) & (full <= HI + 1e-9)).all()
    zero = make_env(4, dataclasses.replace(MYOSUITE, target_distance=0.0, start=start))
    obs = zero.reset()
    assert np.abs(obs[:, J["pose_err"]]).max() < 1e-6  # targets on the start pose


def test_target_pool_picks_nested_fixed_targets(make_env) -> None:
    # Pool k: the first k of one fixed sequence of full-range draws, whatever the env's seed.
    assert ((TARGET_POOL >= LO) & (TARGET_POOL <= HI)).all()
    for k in (1, 8):
        for seed in (0, 1):
            env = make_env(64, dataclasses.replace(PAPER, target_pool=k), seed=seed)
            env.reset()
            env.reset()  # a second episode each: still from the pool
            full = 2.0 * env.target  # the rest start, target_distance 0.5
            hits = np.isclose(full[:, None, :], TARGET_POOL[None, :k, :], atol=1e-12).all(-1)
            assert (hits.sum(axis=1) == 1).all()
            assert len(set(hits.argmax(axis=1))) == k  # 64 episodes use all of 1 or 8
    fresh = make_env(64, PAPER)
    fresh.reset()
    hits = np.isclose(2.0 * fresh.target[:, None, :], TARGET_POOL[None], atol=1e-12).all(-1)
    assert not hits.any()  # target_pool 0: fresh draws, as MyoSuite
    with pytest.raises(ValueError, match="target_pool must be in"):
        dataclasses.replace(PAPER, target_pool=-1)


def test_init_distance_is_the_sds_reset(make_env) -> None:
    d = 0.25
    env = make_env(8, dataclasses.replace(MYOSUITE, init_distance=d))
    obs = env.reset().astype(np.float64)
    want = (1 - d) * env.target + d * env.start_qpos
    assert obs[:, J["hand_qpos"]] == pytest.approx(want, abs=1e-6)
    on_target = make_env(2, dataclasses.replace(MYOSUITE, init_distance=0.0))
    assert np.abs(on_target.reset()[:, J["pose_err"]]).max() < 1e-6


def test_reward_terms(make_env) -> None:
    params = dataclasses.replace(
        MYOSUITE, start="rest", target_distance=0.5, init_distance=0.1, pose_threshold=0.3,
        far_threshold=5.0, weight_solved=3.0, weight_act_reg=0.7,
    )  # fmt: skip
    env = make_env(4, params)
    seen = set()
    for _, r in helpers.steps_until_an_end(env, 20, lambda a: 0.2 * a - 0.6):
        e = helpers.block_norms(r.observation, J, "pose_err")
        act = helpers.block_norms(r.observation, J, "act") / 39
        bonus = (e < 0.3) + (e < 0.45).astype(float)
        want = -e + 4.0 * bonus - 50.0 * (e > 5.0) - 0.7 * act + 3.0 * (e < 0.3)
        assert r.reward == pytest.approx(want, abs=1e-4)
        seen |= set(bonus.tolist())
    assert not (r.terminated | r.truncated).any()  # every step of the 20 checked
    assert 2.0 in seen and len(seen) >= 2  # both bonuses paid, and not always


def test_far_error_terminates(make_env) -> None:
    params = dataclasses.replace(MYOSUITE, pose_threshold=0.1, far_threshold=2.0)
    env = make_env(8, params)
    env.reset()
    actions = helpers.random_actions(8)
    ended = np.zeros(8, dtype=bool)
    for _ in range(100):
        r = env.step(next(actions))
        e = np.linalg.norm(r.observation[:, J["pose_err"]].astype(np.float64), axis=1)
        running = ~ended
        assert (r.terminated[running] == (e[running] > 2.0)).all()
        assert (r.reward[running & r.terminated] < -40.0).all()  # the penalty, weight 50
        ended |= r.terminated | r.truncated
        if ended.all():
            break
    assert r.terminated.any()


def test_solved_fraction_counts_the_full_horizon(make_env) -> None:
    # Targets near rest, solved while the error stays small, terminated once it grows.
    params = dataclasses.replace(
        MYOSUITE, start="rest", target_distance=0.1, pose_threshold=0.5, far_threshold=1.0
    )
    r = helpers.check_free_hand_episode_stats(make_env(4, params), J, "pose_err", 0.5, "pose_error")
    assert (r.episode["episode_length"] < 100).any()  # some ended early
    assert r.episode["solved_fraction"].max() > 0.0


def test_done_envs_stay_frozen(make_env) -> None:
    params = dataclasses.replace(MYOSUITE, pose_threshold=0.01, far_threshold=0.02)
    helpers.check_done_envs_stay_frozen(make_env(2, params))


def test_seeding_is_deterministic(make_env) -> None:
    # Same seed -> same rollout and other seed -> other rollout: test_contract.py.
    params = dataclasses.replace(MYOSUITE, target_distance=0.5, init_distance=0.5)
    helpers.check_seeding_beyond_the_contract(make_env, params, 4)


def test_instability_ends_only_that_episode(make_env) -> None:
    r = helpers.check_instability_ends_only_that_episode(make_env)
    assert np.isfinite(r.episode["pose_error"]).all()  # the last finite error


def test_recording_hooks(make_env) -> None:
    env = make_env(3, PAPER)
    r, rec = helpers.recorded_step(env)
    assert rec["qpos"].shape == (3, 23) and rec["ctrl"].shape == (3, 39)
    assert rec["qpos"] == pytest.approx(r.observation[:, J["hand_qpos"]], abs=1e-6)
    assert rec["muscle_act"] == pytest.approx(r.observation[:, J["act"]], abs=1e-6)
    assert rec["ctrl"][0] == pytest.approx(env.sim.datas[0].ctrl)
    weights = (1.0, 0.0, 1.0, 0.0, 1.0)  # the paper's pose, penalty, solved
    names = ("pose", "bonus", "penalty", "act_reg", "solved")
    helpers.check_recorded_reward(rec, names, weights, r.reward)
    ep = env.episode_record()
    assert set(ep) == {"target_qpos", "start_qpos", "init_qpos"}
    assert ep["target_qpos"].shape == (3, 23) and np.array_equal(ep["target_qpos"], env.target)


def test_target_sites_show_the_target_pose_fingertips(make_env) -> None:
    env = make_env(1)
    env.reset()
    model = env.sync_target_sites(0)
    d = mujoco.MjData(model)
    d.qpos[:] = env.target[0]
    mujoco.mj_kinematics(model, d)
    want = d.site_xpos[env.scene.tip_site]
    mujoco.mj_kinematics(model, d)
    assert d.site_xpos[env.scene.target_site] == pytest.approx(want, abs=1e-9)


def test_far_threshold_default_is_two_pi() -> None:
    assert MYOSUITE.far_threshold == pytest.approx(2 * math.pi)
    with pytest.raises(ValueError):
        dataclasses.replace(MYOSUITE, start="sideways")
    with pytest.raises(ValueError):
        dataclasses.replace(MYOSUITE, target_distance=1.5)
