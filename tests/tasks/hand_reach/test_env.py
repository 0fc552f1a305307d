"""HandReachEnv semantics: layout, target sampling, reward, far check, metrics, seeding."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import pytest

from curriculum_rl.envs.mujoco_batch import muscle_ctrl
from curriculum_rl_tasks.hand_reach.env import BOX_HIGH, BOX_LOW, OBS_LAYOUT
from curriculum_rl_tasks.hand_reach.params import MYOSUITE
from curriculum_rl_tasks.myohand import hand_spec
from tests.tasks import helpers

from .conftest import J

DT = 0.02
# Never-failing targets, for checks that need whole episodes.
NO_FAR = dataclasses.replace(MYOSUITE, far_threshold=1e9)


def _tips(env, i: int) -> np.ndarray:  # noqa: ANN001
    """Env ``i``'s fingertips from an independent kinematics pass over a copy of its data."""
    m, d = env.sim.models[i], copy.copy(env.sim.datas[i])
    mujoco.mj_kinematics(m, d)
    return np.concatenate([d.site_xpos[m.site(t).id] for t in hand_spec.TIP_SITES])


def test_protocol(make_env) -> None:
    helpers.check_protocol(make_env, 115, 100, DT, ("reach_error", "effort"))


def _check_layout(env, obs: np.ndarray, i: int) -> None:  # noqa: ANN001
    d = env.sim.datas[i]
    o = obs[i].astype(np.float64)
    tol = dict(abs=2e-6, rel=1e-6)
    tips = _tips(env, i)
    assert o[J["hand_qpos"]] == pytest.approx(d.qpos, **tol)
    assert o[J["hand_qvel_dt"]] == pytest.approx(d.qvel * DT, **tol)
    assert o[J["tip_pos"]] == pytest.approx(tips, **tol)
    assert o[J["reach_err"]] == pytest.approx(env.target[i] - tips, **tol)
    assert o[J["act"]] == pytest.approx(d.act, **tol)


def test_observation_layout(make_env) -> None:
    assert [(k, s.start, s.stop) for k, s in J.items()] == [
        ("hand_qpos", 0, 23), ("hand_qvel_dt", 23, 46), ("tip_pos", 46, 61),
        ("reach_err", 61, 76), ("act", 76, 115),
    ]  # fmt: skip
    env = make_env(2, NO_FAR)
    first, obs = helpers.check_observation_rows(env, _check_layout, 5)
    assert not first[:, J["hand_qpos"]].any()  # the open hand, qpos0
    assert first[0, J["tip_pos"]] == pytest.approx(env.scene.tip0.ravel(), abs=1e-6)
    assert np.abs(obs[:, J["tip_pos"]] - env.scene.tip0.ravel()).max() > 1e-3  # fingers moved


def test_proprio_variant(make_env) -> None:
    env, obs = helpers.proprio_observation(make_env, NO_FAR)
    layout = OBS_LAYOUT["proprio"]
    assert env.observation_size == 209 and layout["tip_pos"] == slice(140, 155)
    helpers.check_muscle_state(env, obs, 0)
    assert obs[0, layout["tip_pos"]] == pytest.approx(_tips(env, 0), abs=2e-6)


def test_stepping_is_plain_mj_step(make_env) -> None:
    env = make_env(1, NO_FAR, seed=2)
    env.reset()
    m = env.sim.models[0]
    ref = mujoco.MjData(m)
    actions = helpers.random_actions(1)
    for _ in range(20):
        a = next(actions)
        r = env.step(a)
        ref.ctrl[:] = muscle_ctrl(a[0])
        mujoco.mj_step(m, ref, 10)
    d = env.sim.datas[0]
    assert np.array_equal(d.qpos, ref.qpos) and np.array_equal(d.act, ref.act)
    mujoco.mj_kinematics(m, ref)
    assert r.observation[0, J["tip_pos"]] == pytest.approx(
        ref.site_xpos[env.scene.tip_site].ravel(), abs=1e-6
    )


def test_targets_come_from_the_boxes(make_env) -> None:
    env = make_env(64)
    env.reset()
    t = env.target
    assert ((t >= BOX_LOW - 1e-12) & (t <= BOX_HIGH + 1e-12)).all()
    assert (np.ptp(t, axis=0) > 0.8 * (BOX_HIGH - BOX_LOW)).all()
    # The open hand starts 0.14-0.29 m (MyoSuite's figure) from uniform box targets.
    e = np.linalg.norm(t - env.scene.tip0.ravel(), axis=1)
    assert 0.14 <= e.min() and e.max() <= 0.29


@pytest.mark.parametrize("region", [0.0, 0.3])
def test_target_region_pulls_the_boxes_to_the_start_tips(make_env, region: float) -> None:
    env = make_env(32, dataclasses.replace(MYOSUITE, target_region=region))
    obs = env.reset()
    tip0 = env.scene.tip0.ravel()
    if region == 0.0:
        assert np.abs(obs[:, J["reach_err"]]).max() < 1e-6
        return
    full = tip0 + (env.target - tip0) / region
    assert ((full >= BOX_LOW - 1e-9) & (full <= BOX_HIGH + 1e-9)).all()
    e = np.linalg.norm(obs[:, J["reach_err"]].astype(np.float64), axis=1)
    assert e.max() <= region * 0.29 + 1e-6


def test_reward_terms(make_env) -> None:
    params = dataclasses.replace(NO_FAR, target_region=0.2, weight_act_reg=0.5, weight_solved=2.0)
    env = make_env(4, params)
    seen = set()
    for _, r in helpers.steps_until_an_end(env, 15, lambda a: 0.3 * a - 0.5):
        e = helpers.block_norms(r.observation, J, "reach_err")
        act = helpers.block_norms(r.observation, J, "act") / 39
        bonus = (e < 0.125) + (e < 0.0625).astype(float)
        want = -e + 4.0 * bonus - 0.5 * act + 2.0 * (e < 0.0625)
        assert r.reward == pytest.approx(want, abs=1e-4)
        seen |= set(bonus.tolist())
    assert not (r.terminated | r.truncated).any()  # every step of the 15 checked
    assert 2.0 in seen


def test_far_check_starts_at_step_two(make_env) -> None:
    # Every target is ~0.2 m away: beyond a far threshold of 0.1 from the first step on.
    env = make_env(3, dataclasses.replace(MYOSUITE, far_threshold=0.1))
    env.reset()
    r1 = env.step(np.zeros((3, 39)))
    assert not r1.terminated.any() and r1.episode["episode_length"] == pytest.approx([1, 1, 1])
    e1 = np.linalg.norm(r1.observation[:, J["reach_err"]].astype(np.float64), axis=1)
    assert (e1 > 0.1).all() and r1.reward == pytest.approx(-e1, abs=1e-5)  # no penalty yet
    r2 = env.step(np.zeros((3, 39)))
    e2 = np.linalg.norm(r2.observation[:, J["reach_err"]].astype(np.float64), axis=1)
    assert r2.terminated.all() and r2.reward == pytest.approx(-e2 - 50.0, abs=1e-5)
    assert r2.episode["episode_length"] == pytest.approx([2, 2, 2])
    late = make_env(1, dataclasses.replace(MYOSUITE, far_threshold=0.1, far_check_step=4))
    late.reset()
    ended = [bool(late.step(np.zeros((1, 39))).terminated[0]) for _ in range(4)]
    assert ended == [False, False, False, True]


def test_myosuite_far_threshold_spares_random_actions(make_env) -> None:
    env = make_env(4)
    env.reset()
    actions = helpers.random_actions(4)
    for _ in range(100):
        r = env.step(next(actions))
    assert r.truncated.all() and r.episode["episode_length"] == pytest.approx([100] * 4)


def test_solved_fraction_counts_the_full_horizon(make_env) -> None:
    params = dataclasses.replace(MYOSUITE, target_region=0.1, reach_threshold=0.05,
                                 far_threshold=0.12)  # fmt: skip
    env = make_env(4, params)
    r = helpers.check_free_hand_episode_stats(env, J, "reach_err", 0.05, "reach_error")
    assert (r.episode["episode_length"] < 100).any() and r.episode["solved_fraction"].max() > 0


def test_seeding_is_deterministic(make_env) -> None:
    # Same seed -> same rollout and other seed -> other rollout: test_contract.py.
    params = dataclasses.replace(MYOSUITE, target_region=0.5)
    helpers.check_seeding_beyond_the_contract(make_env, params, 4)


def test_instability_ends_only_that_episode(make_env) -> None:
    helpers.check_instability_ends_only_that_episode(make_env)


def test_recording_hooks(make_env) -> None:
    env = make_env(3)
    r, rec = helpers.recorded_step(env)
    assert rec["tip_pos"] == pytest.approx(r.observation[:, J["tip_pos"]], abs=1e-6)
    assert rec["qpos"].shape == (3, 23) and rec["ctrl"].shape == (3, 39)
    names = ("reach", "bonus", "penalty", "act_reg", "solved")
    helpers.check_recorded_reward(rec, names, (1.0, 4.0, 50.0, 0.0, 0.0), r.reward)
    ep = env.episode_record()
    assert ep["target_pos"].shape == (3, 15) and np.array_equal(ep["target_pos"], env.target)


def test_target_sites_show_the_targets(make_env) -> None:
    env = make_env(1)
    env.reset()
    model = env.sync_target_sites(0)
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    assert d.site_xpos[env.scene.target_site].ravel() == pytest.approx(env.target[0], abs=1e-12)
