"""BaodingEnv semantics: layout, targets, termination, Equation 1, seeding, params, DR, faults."""

from __future__ import annotations

import copy
import dataclasses
import math

import mujoco
import numpy as np
import pytest

from curriculum_rl.envs.batched import CONDITION, RecordableEnv
from curriculum_rl_tasks.baoding import scene as bm
from curriculum_rl_tasks.baoding.env import OBS_LAYOUT
from curriculum_rl_tasks.baoding.params import CCW, CW, HOLD, PHASE_1, PHASE_2, START_ANGLE
from curriculum_rl_tasks.myohand import hand_spec
from tests.tasks import helpers

from .conftest import NO_DROP, J, target_angle, target_local, wrap

DT = 0.025


def test_protocol(make_env) -> None:
    helpers.check_protocol(make_env, 86, 200, DT, ("effort", CONDITION))


def test_reset_state(make_env) -> None:
    env = make_env(2)
    obs = env.reset()
    assert obs[:, J["hand_qpos"]] == pytest.approx(
        np.tile(hand_spec.palm_up_qpos(), (2, 1)), abs=1e-7
    )
    assert obs[:, J["ball1_pos"]] == pytest.approx(
        np.tile(bm.LEGACY_BALL_START[0], (2, 1)), abs=2e-5
    )
    assert obs[:, J["ball2_pos"]] == pytest.approx(
        np.tile(bm.LEGACY_BALL_START[1], (2, 1)), abs=2e-5
    )
    for key in ("ball1_vel_dt", "ball2_vel_dt", "act"):
        assert not obs[:, J[key]].any()
    # P1 targets start on the balls: both within the success radius.
    assert np.linalg.norm(obs[:, J["target1_err"]], axis=1).max() < 0.015
    assert np.linalg.norm(obs[:, J["target2_err"]], axis=1).max() < 0.015


def _check_layout(env, obs: np.ndarray, i: int) -> None:  # noqa: ANN001
    """Every slice of env ``i``'s observation against an independent read of its MjData."""
    m, d = env.sync_target_sites(i), copy.copy(env.sim.datas[i])
    mujoco.mj_kinematics(m, d)
    o = obs[i].astype(np.float64)
    sc = env.scene
    tol = dict(abs=2e-6, rel=1e-6)
    assert o[J["hand_qpos"]] == pytest.approx(d.qpos[:23], **tol)
    for k, (pos, vel) in enumerate((("ball1_pos", "ball1_vel_dt"), ("ball2_pos", "ball2_vel_dt"))):
        assert o[J[pos]] == pytest.approx(d.site_xpos[sc.ball_site[k]], **tol)
        dof = sc.ball_qvel[k]
        assert o[J[vel]] == pytest.approx(d.qvel[dof : dof + 3] * DT, **tol)
    t1, t2 = d.site_xpos[sc.target_site[0]], d.site_xpos[sc.target_site[1]]
    assert o[J["target1_pos"]] == pytest.approx(t1, **tol)
    assert o[J["target2_pos"]] == pytest.approx(t2, **tol)
    assert o[J["target1_err"]] == pytest.approx(t1 - d.site_xpos[sc.ball_site[0]], **tol)
    assert o[J["target2_err"]] == pytest.approx(t2 - d.site_xpos[sc.ball_site[1]], **tol)
    assert o[J["act"]] == pytest.approx(d.act, **tol)


def test_observation_layout(make_env) -> None:
    assert [(k, s.start, s.stop) for k, s in J.items()] == [
        ("hand_qpos", 0, 23), ("ball1_pos", 23, 26), ("ball1_vel_dt", 26, 29),
        ("ball2_pos", 29, 32), ("ball2_vel_dt", 32, 35), ("target1_pos", 35, 38),
        ("target2_pos", 38, 41), ("target1_err", 41, 44), ("target2_err", 44, 47),
        ("act", 47, 86),
    ]  # fmt: skip
    _, obs = helpers.check_observation_rows(make_env(2), _check_layout, 4)
    assert obs[:, J["act"]].min() > 0.0  # muscles activated


def test_proprio_variant(make_env) -> None:
    env, obs = helpers.proprio_observation(make_env)
    layout = OBS_LAYOUT["proprio"]
    assert env.observation_size == 180 and layout["act"] == slice(141, 180)
    assert obs.shape == (2, 180)
    helpers.check_muscle_state(env, obs, 1)
    joints = OBS_LAYOUT["joints"]
    for key in ("ball1_pos", "target2_err", "act"):
        assert layout[key].stop - layout[key].start == joints[key].stop - joints[key].start


def test_action_mappings(make_env) -> None:
    want = helpers.check_action_mappings(make_env)["linear"]
    assert want[1, :3] == pytest.approx([0.0, 1.0, 0.75])  # linear: clipped, then (a + 1) / 2


@pytest.mark.parametrize(("task", "sign"), [("ccw", 1.0), ("cw", -1.0), ("hold", 0.0)])
def test_target_trajectory(make_env, task: str, sign: float) -> None:
    period = 4.0
    params = dataclasses.replace(
        NO_DROP, task=task, period=period, x_radius=(0.02, 0.03), y_radius=(0.022, 0.032),
        init_angle_limit=None,
    )  # fmt: skip
    env = make_env(2, params)
    obs = env.reset()
    code = {"ccw": CCW, "cw": CW, "hold": HOLD}[task]
    theta0 = []
    radii = []
    for i in range(2):
        local = target_local(env, obs, i)
        # Targets ride on the trapezium frame at z = -0.02, on an ellipse, opposite each other.
        assert local[:, 2] == pytest.approx([-0.02, -0.02], abs=2e-6)
        xr, yr = env.x_radius[i], env.y_radius[i]
        assert 0.02 <= xr <= 0.03 and 0.022 <= yr <= 0.032
        assert ((local[:, 0] + 0.0125) / xr) ** 2 + ((local[:, 1] + 0.07) / yr) ** 2 == (
            pytest.approx([1.0, 1.0], abs=1e-3)
        )
        ang = target_angle(local, xr, yr)
        assert wrap(ang[0] - ang[1] - math.pi) == pytest.approx(0.0, abs=1e-3)
        theta0.append(ang[0])
        radii.append((xr, yr))
    actions = helpers.random_actions(2)
    for k in range(1, 201):
        result = env.step(next(actions))
        if k in (1, 2, 37, 100, 200):
            for i in range(2):
                # Step k shows the target of counter k - 1.
                want = theta0[i] + sign * 2.0 * math.pi * (k - 1) * DT / period
                got = target_angle(target_local(env, result.observation, i), *radii[i])
                assert wrap(got[0] - want) == pytest.approx(0.0, abs=2e-3)
    assert result.truncated.all() and not result.terminated.any()
    assert result.episode["episode_length"] == pytest.approx([200, 200])
    assert result.episode[CONDITION] == pytest.approx([code, code])


def test_static_period_holds_the_targets(make_env) -> None:
    env = make_env(1, dataclasses.replace(NO_DROP, period=math.inf, rsi_probability=1.0))
    obs = env.reset()
    start = target_angle(target_local(env, obs, 0), 0.025, 0.028)
    actions = helpers.random_actions(1)
    for _ in range(10):
        obs = env.step(next(actions)).observation
    assert target_angle(target_local(env, obs, 0), 0.025, 0.028) == pytest.approx(start, abs=1e-3)


def test_start_angle_rules(make_env) -> None:
    n = 24
    limit = 0.3 * math.pi
    cases = {
        "limit": dataclasses.replace(PHASE_1, init_angle_limit=limit),
        "uniform": dataclasses.replace(PHASE_1, init_angle_limit=None),
        "overlap": dataclasses.replace(PHASE_1, init_angle_limit=None, overlap_probability=1.0),
        "rsi": dataclasses.replace(PHASE_1, rsi_probability=1.0),
    }
    angles = {}
    for name, params in cases.items():
        env = make_env(n, params)
        obs = env.reset()
        angles[name] = np.array(
            [target_angle(target_local(env, obs, i), 0.025, 0.028)[0] for i in range(n)]
        )
    assert np.abs(wrap(angles["limit"] - START_ANGLE)).max() <= limit + 1e-3
    assert np.abs(wrap(angles["limit"] - START_ANGLE)).max() > 0.5 * limit
    assert np.abs(wrap(angles["overlap"] - START_ANGLE)).max() < 1e-3
    assert np.ptp(np.cos(angles["uniform"])) > 1.5  # spread around the whole ellipse
    assert np.ptp(np.cos(angles["rsi"])) > 1.5


def _zero_action_step(env, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Env ``i``'s start state after one zero-action control step, computed apart from the env:
    ``(targets' world x, y [2, 2], muscle activations [39])``."""
    m = env.sim.models[i]
    d = mujoco.MjData(m)
    d.qpos[: hand_spec.NUM_JOINTS] = hand_spec.palm_up_qpos()
    d.ctrl[:] = 1.0 / (1.0 + math.exp(2.5))  # the sigmoid map of a = 0
    mujoco.mj_step(m, d, 10)
    mujoco.mj_kinematics(m, d)
    trap = env.scene.trapezium
    local = bm.target_local(env.theta0[i] + np.array([0.0, -math.pi]), 0.025, 0.028)
    targets = d.xpos[trap] + local @ d.xmat[trap].reshape(3, 3).T
    return targets[:, :2], d.act.copy()


def test_reference_rsi_relocates_the_balls_after_one_zero_action_step(make_env) -> None:
    """F1: the balls' x, y go where the targets were after one zero-action step, at their start
    height; the hand is back at its start pose with zero velocity and that step's activation."""
    env = make_env(4, dataclasses.replace(NO_DROP, period=20.0, rsi_probability=1.0))
    obs = env.reset()
    start_z = env.scene.ball_start[:, 2]
    for i in range(4):
        targets_xy, act = _zero_action_step(env, i)
        for b, adr in enumerate(env.scene.ball_qpos):
            assert env.qpos[i, adr : adr + 2] == pytest.approx(targets_xy[b], abs=1e-9)
            assert env.qpos[i, adr + 2] == pytest.approx(start_z[b], abs=1e-12)
        assert obs[i, J["hand_qpos"]] == pytest.approx(hand_spec.palm_up_qpos(), abs=1e-6)
        assert not env.qvel[i].any()
        assert obs[i, J["act"]] == pytest.approx(act, abs=1e-6) and act.min() > 0.0
        # The reset observation shows the targets on the start pose: a few mm from the balls,
        # since the hand moved during the zero-action step.
        for b in (1, 2):
            assert np.abs(obs[i, J[f"target{b}_err"]][:2]).max() < 5e-3
    # The trajectory runs one step ahead: step 1 aims at counter 1, and 200 agent steps remain.
    first = env.step(np.zeros((4, 39)))
    angle = target_angle(target_local(env, first.observation, 0), 0.025, 0.028)
    expected = env.theta0[0] + 2.0 * math.pi * DT / 20.0 * np.array([1.0, 1.0]) - [0.0, math.pi]
    assert wrap(angle - expected) == pytest.approx(0.0, abs=1e-6)
    for _ in range(199):
        result = env.step(np.zeros((4, 39)))
    assert result.truncated.all() and (result.episode["episode_length"] == 200).all()


def test_reference_rsi_gives_every_episode_a_random_phase(make_env) -> None:
    """F1: in an RSI stage the random phase applies in every episode; rsi_probability gates only
    the relocation (the other episodes start with the balls at their default places)."""
    env = make_env(32, dataclasses.replace(PHASE_1, rsi_probability=0.5))
    env.reset()
    assert np.ptp(np.cos(env.theta0)) > 1.5
    relocated = env.target_lead == 1
    assert 4 < relocated.sum() < 28
    default = env.scene.ball_start
    for i in np.flatnonzero(~relocated):
        for b, adr in enumerate(env.scene.ball_qpos):
            assert env.qpos[i, adr : adr + 3] == pytest.approx(default[b], abs=1e-12)


def test_above_hand_rsi_puts_the_balls_on_the_targets(make_env) -> None:
    env = make_env(6, dataclasses.replace(PHASE_1, rsi_probability=1.0), rsi="above_hand")
    obs = env.reset()
    for b in (1, 2):
        err = obs[:, J[f"target{b}_err"]]
        assert np.abs(err[:, :2]).max() < 1e-6  # same x, y
    # Placed 5 mm clear of the hand (no initial penetration), so they settle onto it.
    for i in range(6):
        m, d = env.sim.models[i], env.sim.datas[i]
        for b in env.scene.ball_geom:
            gap = min(mujoco.mj_geomDistance(m, d, int(b), int(h), 0.1, None)
                      for h in env.scene.hand_geoms)  # fmt: skip
            assert 0.005 - 1e-6 <= gap <= 0.005 + 2e-5  # the clearance, to 0.01 mm above
    assert not env.target_lead.any()
    for _ in range(3):
        result = env.step(np.full((6, 39), -1.0))
    assert not result.terminated.any()


def test_finger_noise(make_env) -> None:
    """F4: one draw for the three thumb joints, one for the twelve finger flexions."""
    env = make_env(8, dataclasses.replace(PHASE_1, finger_noise=1.0))
    q = env.reset()[:, J["hand_qpos"]].astype(np.float64)
    thumb, fingers = [4, 5, 6], [7, 9, 10, 11, 13, 14, 15, 17, 18, 19, 21, 22]
    assert np.ptp(q[:, thumb], axis=1) == pytest.approx(0.0, abs=1e-6)
    assert np.ptp(q[:, fingers], axis=1) == pytest.approx(0.0, abs=1e-6)
    assert np.abs(q[:, thumb]).max() <= math.radians(10) + 1e-6
    assert q[:, fingers].min() >= 0.0 and q[:, fingers].max() <= math.radians(30) + 1e-6
    assert np.abs(q[:, thumb]).max() > math.radians(5) and q[:, fingers].max() > math.radians(20)
    others = [i for i in range(1, 23) if i not in thumb + fingers]
    assert not q[:, others].any() and q[:, 0] == pytest.approx(-1.57)


def test_drop_terminates(make_env) -> None:
    env = make_env(4)
    env.reset()
    actions = helpers.random_actions(4)
    ended = np.zeros(4, dtype=bool)
    for _ in range(80):
        r = env.step(next(actions))
        z = np.minimum(r.observation[:, 25], r.observation[:, 31])
        running = ~ended
        assert (r.terminated[running] == (z[running] < 1.3)).all()
        assert not r.truncated.any()
        ended |= r.terminated
        if ended.all():
            break
    assert ended.all()


def test_reward_terms(make_env) -> None:
    params = dataclasses.replace(PHASE_1, weight_act_reg=0.7, weight_pos_dist_2=2.0)
    env = make_env(4, params)
    env.reset()
    actions = helpers.random_actions(4)
    for _ in range(6):
        r = env.step(next(actions))
        o = r.observation.astype(np.float64)
        d1 = np.linalg.norm(o[:, J["target1_err"]], axis=1)
        d2 = np.linalg.norm(o[:, J["target2_err"]], axis=1)
        alive = np.minimum(o[:, 25], o[:, 31]) >= 1.3
        solved = (d1 < 0.015) & (d2 < 0.015) & alive
        act = np.linalg.norm(o[:, J["act"]], axis=1) / 39
        want = -d1 - 2.0 * d2 + alive + 5.0 * solved - 0.7 * act
        assert r.reward == pytest.approx(want, abs=1e-5)


def test_solved_fraction_is_equation_1(make_env) -> None:
    # Huge success radius: every step solved while the balls are up.
    params = dataclasses.replace(NO_DROP, success_radius=10.0)
    env = make_env(2, params)
    env.reset()
    actions = helpers.random_actions(2)
    rewards, effort = [], []
    for _ in range(200):
        r = env.step(next(actions))
        rewards.append(r.reward)
        effort.append(np.linalg.norm(r.observation[:, J["act"]].astype(np.float64), axis=1) / 39)
    assert r.truncated.all()
    assert r.episode["solved_fraction"] == pytest.approx([1.0, 1.0])
    assert r.episode["episode_return"] == pytest.approx(np.sum(rewards, axis=0), rel=1e-6)
    assert r.episode["effort"] == pytest.approx(np.mean(effort, axis=0), rel=1e-5)
    assert r.episode["unstable"] == pytest.approx([0.0, 0.0])


def test_early_drop_counts_remaining_steps_unsolved(make_env) -> None:
    env = make_env(3, dataclasses.replace(PHASE_1, success_radius=10.0))
    env.reset()
    actions = helpers.random_actions(3)
    lengths = {}
    while len(lengths) < 3:
        r = env.step(next(actions))
        for i in np.flatnonzero(r.terminated):
            if i not in lengths:
                lengths[i] = int(r.episode["episode_length"][i])
                # Solved on every step but the drop step; the steps never played count as 0.
                assert r.episode["solved_fraction"][i] == pytest.approx((lengths[i] - 1) / 200)
    assert max(lengths.values()) < 100


def test_done_envs_stay_frozen(make_env) -> None:
    helpers.check_done_envs_stay_frozen(
        make_env(2, dataclasses.replace(PHASE_1, drop_threshold=10.0))
    )


def test_seeding_is_deterministic(make_env) -> None:
    # Same seed -> same rollout and other seed -> other rollout: test_contract.py.
    params = dataclasses.replace(PHASE_2, rsi_probability=0.5, finger_noise=0.5)
    helpers.check_seeding_beyond_the_contract(make_env, params, 4)


def test_random_task_draws_all_conditions(make_env) -> None:
    env = make_env(30, dataclasses.replace(PHASE_1, task="random"))
    env.reset()
    counts = np.bincount(env.condition, minlength=3)
    assert (counts >= 4).all()
    r = env.step(np.zeros((30, 39)))
    assert r.episode[CONDITION] == pytest.approx(env.condition)


def test_domain_randomisation_myosuite_3_is_consistent(make_env) -> None:
    env = make_env(2, PHASE_2, ball_physics="myosuite_3")
    env.reset()
    spec = bm.build_baoding_spec()
    for i in range(2):
        m = env.sim.models[i]
        assert m is not env.sim.base_model  # a private copy
        for b, name in enumerate(bm.BALL_NAMES):
            radius, mass, *friction = env.ball_physics[i, b]
            assert 0.018 <= radius <= 0.024 and 0.03 <= mass <= 0.3
            assert (np.abs(np.array(friction) - (1.0, 0.005, 1e-4)) <= (0.2, 0.001, 2e-5)).all()
            geom = spec.geom(name)
            geom.size, geom.mass, geom.friction = [radius, 0.0, 0.0], mass, friction
        fresh = hand_spec.compile_spec(spec)
        for field in ("geom_size", "geom_rbound", "geom_aabb", "geom_friction", "body_mass",
                      "body_inertia", "body_invweight0", "dof_invweight0", "dof_M0",
                      "body_subtreemass", "bvh_aabb"):  # fmt: skip
            assert np.allclose(getattr(m, field), getattr(fresh, field), rtol=1e-9, atol=1e-12)
        assert m.stat.meaninertia == pytest.approx(fresh.stat.meaninertia, rel=1e-12)
    # Nominal-physics envs share the base model.
    env1 = make_env(2, PHASE_1)
    env1.reset()
    assert all(m is env1.sim.base_model for m in env1.sim.models)


def test_domain_randomisation_reference_2022_writes_only_mass_size_friction(make_env) -> None:
    """F2 (the default): the 2022 code skipped mj_setConst, so everything derived from the
    balls keeps the nominal ball's values."""
    env = make_env(2, PHASE_2)
    env.reset()
    nominal = env.sim.base_model
    for i in range(2):
        m = env.sim.models[i]
        assert m is not nominal
        for b in range(2):
            g, body = env.scene.ball_geom[b], env.scene.ball_body[b]
            radius, mass, *friction = env.ball_physics[i, b]
            assert (m.geom_size[g, 0], m.body_mass[body]) == (radius, mass)
            assert m.geom_friction[g] == pytest.approx(friction, abs=0)
        changed = {"geom_size", "body_mass", "geom_friction"}
        for field in ("geom_size", "geom_rbound", "geom_aabb", "geom_friction", "body_mass",
                      "body_inertia", "body_invweight0", "dof_invweight0", "dof_M0",
                      "body_subtreemass", "bvh_aabb"):  # fmt: skip
            same = np.array_equal(getattr(m, field), getattr(nominal, field))
            assert same != (field in changed), field
        assert m.stat.meaninertia == nominal.stat.meaninertia


def test_instability_ends_only_that_episode(make_env) -> None:
    helpers.check_instability_ends_only_that_episode(make_env)


def test_recordable_env(make_env) -> None:
    env = make_env(3, PHASE_2)
    assert isinstance(env, RecordableEnv)
    r, rec = helpers.recorded_step(env)
    assert rec["qpos"].shape == (3, 23) and rec["ctrl"].shape == (3, 39)
    assert rec["qpos"] == pytest.approx(r.observation[:, J["hand_qpos"]], abs=1e-6)
    assert rec["muscle_act"] == pytest.approx(r.observation[:, J["act"]], abs=1e-6)
    assert rec["ctrl"][0] == pytest.approx(env.sim.datas[0].ctrl)
    names = ("pos_dist_1", "pos_dist_2", "alive", "solved", "act_reg")
    helpers.check_recorded_reward(rec, names, (1.0, 1.0, 1.0, 5.0, 0.0), r.reward)
    ep = env.episode_record()
    assert ep[CONDITION] == pytest.approx(env.condition)
    assert ((ep["mass_1"] >= 0.03) & (ep["mass_1"] <= 0.3)).all()
    assert ((ep["period"] >= 4.0) & (ep["period"] <= 6.0)).all()
    assert {"size_2", "friction_2_0", "x_radius", "y_radius", "start_angle"} <= set(ep)
