"""PenEnv semantics: layout, goals, RSI, reward, solved/drop, metrics, seeding, faults."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import pytest

from curriculum_rl_tasks.myohand import clearance, object_scene, rotations
from curriculum_rl_tasks.myohand.object_env import RSI_CLEARANCE
from curriculum_rl_tasks.pen import scene as pm
from curriculum_rl_tasks.pen.env import OBS_LAYOUT
from curriculum_rl_tasks.pen.params import MYOSUITE, PAPER, REWARD_TERMS
from tests.tasks import helpers

from .conftest import HOLD, NO_DROP, J

DT = 0.01


def test_protocol(make_env) -> None:
    stats = ("success", "effort", "final_pos_dist", "final_rot_cos")
    assert helpers.check_protocol(make_env, 83, 100, DT, stats).frame_skip == 5


def test_observation_layout_is_myosuites() -> None:
    assert [(k, s.start, s.stop) for k, s in J.items()] == [
        ("hand_qpos", 0, 23), ("obj_pos", 23, 26), ("obj_vel_dt", 26, 32), ("obj_rot", 32, 35),
        ("obj_des_rot", 35, 38), ("obj_err_pos", 38, 41), ("obj_err_rot", 41, 44),
        ("act", 44, 83),
    ]  # fmt: skip
    assert OBS_LAYOUT["proprio"]["act"] == slice(138, 177)


def _check_layout(env, obs: np.ndarray, i: int) -> None:  # noqa: ANN001
    """Every slice of env ``i``'s observation against an independent read of its MjData."""
    m, d = env.sim.models[i], copy.copy(env.sim.datas[i])
    mujoco.mj_kinematics(m, d)
    o = obs[i].astype(np.float64)
    site = {
        n: d.site_xpos[m.site(n).id]
        for n in ("object_top", "object_bottom", "target_top", "target_bottom", "eps_ball")
    }
    pen = d.xpos[env.scene.body]
    axis = (site["object_top"] - site["object_bottom"]) / 0.13
    goal = (site["target_top"] - site["target_bottom"]) / 0.13
    assert o[J["hand_qpos"]] == pytest.approx(d.qpos[:23], abs=1e-6)
    assert o[J["obj_pos"]] == pytest.approx(pen, abs=1e-6)
    assert o[J["obj_vel_dt"]] == pytest.approx(d.qvel[23:29] * DT, rel=1e-5, abs=1e-7)
    assert o[J["obj_rot"]] == pytest.approx(axis, abs=1e-6)
    assert o[J["obj_des_rot"]] == pytest.approx(goal, abs=1e-6)
    assert o[J["obj_err_pos"]] == pytest.approx(pen - site["eps_ball"], abs=1e-6)
    assert o[J["obj_err_rot"]] == pytest.approx(axis - goal, abs=1e-6)
    assert o[J["act"]] == pytest.approx(d.act, abs=1e-6)


def test_observation_matches_the_simulator(make_env) -> None:
    _, obs = helpers.check_observation_rows(make_env(2, seed=1), _check_layout, 8)
    assert np.abs(obs[:, J["obj_vel_dt"]]).max() > 1e-5


def test_reset_state(make_env) -> None:
    env = make_env(3)
    obs = env.reset()
    assert obs[:, J["hand_qpos"]] == pytest.approx(np.tile(object_scene.start_qpos(), (3, 1)))
    assert obs[:, J["obj_pos"]] == pytest.approx(np.tile(pm.LEGACY_PEN_POS, (3, 1)), abs=1e-7)
    start_axis = [np.sin(1.27), 0.0, np.cos(1.27)]
    assert obs[:, J["obj_rot"]] == pytest.approx(np.tile(start_axis, (3, 1)), abs=1e-6)
    for key in ("obj_vel_dt", "act", "obj_err_pos"):
        assert not obs[:, J[key]].any()


def test_proprio_variant(make_env) -> None:
    env, obs = helpers.proprio_observation(make_env)
    assert env.observation_size == 177
    layout = OBS_LAYOUT["proprio"]
    d = helpers.check_muscle_state(env, obs, 0)
    assert obs[0, layout["obj_pos"]] == pytest.approx(d.xpos[env.scene.body], abs=1e-6)


def test_action_mapping_is_baodings(make_env) -> None:
    helpers.check_action_mappings(make_env, ("sigmoid",))


@pytest.mark.parametrize("goal_rot", [(-1.0, 1.0), (-0.25, 0.5), (0.3, 0.3)])
def test_goal_sampling_ranges(make_env, goal_rot) -> None:  # noqa: ANN001
    env = make_env(50, dataclasses.replace(PAPER, goal_rot=goal_rot), seed=5)
    obs = env.reset()
    rec = env.episode_record()
    xy = np.stack([rec["goal_rot_0"], rec["goal_rot_1"]], 1)
    lo, hi = goal_rot
    assert (xy >= lo).all() and (xy <= hi).all() and not env.goal_euler[:, 2].any()
    if hi > lo:
        assert xy.max() - xy.min() > 0.8 * (hi - lo)
    axis = rotations.euler_to_mat(env.goal_euler)[:, :, 2]
    assert obs[:, J["obj_des_rot"]] == pytest.approx(axis, abs=1e-6)
    # (sin y, -sin x cos y, cos x cos y): the goal pen points up, tilted by x and y.
    x, y = xy[:, 0], xy[:, 1]
    assert axis == pytest.approx(
        np.stack([np.sin(y), -np.sin(x) * np.cos(y), np.cos(x) * np.cos(y)], 1)
    )
    quat = np.stack([env.sim.datas[i].mocap_quat[0] for i in range(50)])
    assert np.abs(
        np.einsum(
            "ij,ij->i",
            quat,
            [rotations.mat_to_quat(r) for r in rotations.euler_to_mat(env.goal_euler)],
        )
    ) == pytest.approx(np.ones(50))


def test_rsi_interpolates_between_goal_and_start(make_env) -> None:
    env = make_env(3, dataclasses.replace(PAPER, rsi_probability=1.0, rsi_distance=(1.0, 1.0)))
    env.reset()
    assert env.qpos[:, 23:29] == pytest.approx(np.zeros((3, 6)), abs=1e-12)
    assert not env.start_lift.any()
    env = make_env(16, HOLD, seed=2)
    obs = env.reset()
    cos = np.einsum("ij,ij->i", obs[:, J["obj_rot"]], obs[:, J["obj_des_rot"]])
    assert cos == pytest.approx(np.ones(16), abs=1e-6)  # on the goal
    pos = env.scene.frame.pose(env.qpos[:, 23:29])[0]
    assert pos - np.asarray(pm.LEGACY_PEN_POS) == pytest.approx(
        np.column_stack([np.zeros((16, 2)), env.start_lift]), abs=1e-9
    )
    assert env.start_lift.max() > 0.01 and env.start_lift.max() < 0.075  # upright: lifted
    for i in range(16):
        m, d = env.sim.models[i], copy.copy(env.sim.datas[i])
        mujoco.mj_kinematics(m, d)
        gap = clearance.min_distance(m, d, env.scene.geoms, env.scene.hand_geoms, reach=0.01)
        assert gap >= min(RSI_CLEARANCE, env.scene.start_gap) - 1e-9
    env = make_env(16, dataclasses.replace(PAPER, rsi_probability=1.0), seed=3)
    env.reset()
    rot = env.scene.frame.pose(env.qpos[:, 23:29])[1]
    goal = rotations.euler_to_mat(env.goal_euler)
    left = rotations.rotation_angle(rot, goal)
    whole = rotations.rotation_angle(np.tile(env.scene.frame.rot, (16, 1, 1)), goal)
    assert left == pytest.approx(env.rsi_distance * whole, abs=1e-9)


@pytest.mark.parametrize("distance", [0.0, 0.3, 1.0])
def test_goal_distance_turns_the_goal_from_the_default_orientation(make_env, distance) -> None:  # noqa: ANN001
    """The goal is ``goal_distance`` of the way (slerp) from the pen's default orientation to
    the drawn one: 0 keeps the pen as it lies, 1 is the task's goal."""
    env = make_env(16, dataclasses.replace(PAPER, goal_distance=distance), seed=4)
    obs = env.reset()
    drawn = rotations.euler_to_mat(env.goal_euler)
    start = np.tile(env.scene.frame.rot, (16, 1, 1))
    goal = np.stack([rotations.slerp(env.scene.frame.rot, r, distance) for r in drawn])
    assert obs[:, J["obj_des_rot"]] == pytest.approx(goal[:, :, 2], abs=1e-6)
    assert rotations.rotation_angle(start, goal) == pytest.approx(
        distance * rotations.rotation_angle(start, drawn), abs=1e-9
    )
    cos = np.einsum("ij,ij->i", obs[:, J["obj_rot"]], obs[:, J["obj_des_rot"]])
    if distance == 0.0:  # a hold: the pen lies on its goal from the start
        assert cos == pytest.approx(np.ones(16), abs=1e-6)
    if distance == 1.0:
        assert np.array_equal(env.goal_axis, drawn[:, :, 2])  # no slerp at all


def test_goal_distance_must_be_a_fraction() -> None:
    with pytest.raises(ValueError, match=r"goal_distance must be in \[0, 1\], got 1.5"):
        dataclasses.replace(PAPER, goal_distance=1.5)


def test_reward_terms_and_weights(make_env) -> None:
    env = make_env(4, dataclasses.replace(MYOSUITE, weight_pos_align_diff=2.0, weight_solved=3.0))
    for prev, r in helpers.steps_until_an_end(env, 10):
        obs = r.observation
        d = np.linalg.norm(obs[:, J["obj_err_pos"]], axis=1)
        cos = np.einsum("ij,ij->i", obs[:, J["obj_rot"]], obs[:, J["obj_des_rot"]])
        prev_d = np.linalg.norm(prev[:, J["obj_err_pos"]], axis=1)
        prev_cos = np.einsum("ij,ij->i", prev[:, J["obj_rot"]], prev[:, J["obj_des_rot"]])
        t = {name: env.terms[:, k] for k, name in enumerate(REWARD_TERMS)}
        dropped = d > 0.075
        assert t["pos_align"] == pytest.approx(-d, abs=1e-6)
        assert t["rot_align"] == pytest.approx(cos, abs=1e-6)
        assert t["pos_align_diff"] == pytest.approx(prev_d - d, abs=1e-6)
        assert t["rot_align_diff"] == pytest.approx(cos - prev_cos, abs=1e-6)
        assert t["alive"] == pytest.approx((~dropped).astype(float))
        assert t["drop"] == pytest.approx(-dropped.astype(float))
        assert t["bonus"] == pytest.approx(((cos > 0.9) + 5.0 * (cos > 0.95)) * ~dropped)
        assert t["solved"] == pytest.approx(((cos > 0.95) & ~dropped).astype(float))
        act = obs[:, J["act"]]
        assert t["act_reg"] == pytest.approx(-np.linalg.norm(act, axis=1) / 39, abs=1e-6)
        weights = np.array(env.params[0].weights)
        assert weights.tolist() == [1.0, 1.0, 2.0, 0.0, 0.0, 5.0, 5.0, 10.0, 3.0]
        assert r.reward == pytest.approx(env.terms @ weights, rel=1e-5, abs=1e-5)


def test_drop_terminates(make_env) -> None:
    env = make_env(2)
    env.reset()
    env.sim.datas[1].qpos[24] = 0.08  # 8 cm from the start
    r = env.step(np.zeros((2, 39)))
    assert r.terminated.tolist() == [False, True] and not r.truncated.any()
    assert r.episode["final_pos_dist"][1] > 0.075
    t = dict(zip(REWARD_TERMS, env.terms[1], strict=True))
    assert t["alive"] == 0.0 and t["drop"] == -1.0 and t["solved"] == 0.0 and t["bonus"] == 0.0


def test_hold_metrics(make_env) -> None:
    env = make_env(4, dataclasses.replace(HOLD, drop_threshold=1e9))
    env.reset()
    solved = np.zeros(4)
    for step in range(100):
        running = ~env.done
        r = env.step(np.full((4, 39), -1.0))
        solved += env.terms[:, REWARD_TERMS.index("solved")] * running
        if step == 0:
            assert env.terms[:, REWARD_TERMS.index("solved")].all()  # starts on the goal
    assert r.truncated.all()
    assert r.episode["solved_fraction"] == pytest.approx(solved / 100)
    assert r.episode["success"] == pytest.approx((solved > 5).astype(float))
    assert r.episode["final_rot_cos"] == pytest.approx(
        np.einsum("ij,ij->i", r.observation[:, J["obj_rot"]], r.observation[:, J["obj_des_rot"]]),
        abs=1e-6,
    )


def test_done_envs_stay_frozen(make_env) -> None:
    # drop_threshold 1e-7: both pens drop at once.
    helpers.check_done_envs_stay_frozen(
        make_env(2, dataclasses.replace(PAPER, drop_threshold=1e-7))
    )


def test_seeding_is_deterministic(make_env) -> None:
    # Same seed -> same rollout and other seed -> other rollout: test_contract.py.
    params = dataclasses.replace(PAPER, rsi_probability=0.5)
    helpers.check_seeding_beyond_the_contract(make_env, params, 3)


def test_gimbal_lock_stays_regular(make_env) -> None:
    # A pen axis along the pen body's start x axis puts the middle hinge at -pi/2 (gimbal lock).
    env = make_env(2, dataclasses.replace(NO_DROP, goal_rot=(0.0, 0.0)))
    env.reset()
    frame = env.scene.frame
    lock = frame.rot @ rotations.euler_to_mat(np.array([0.0, -np.pi / 2 + 1e-4, 0.0]))
    for i in range(2):
        env.sim.datas[i].qpos[23:29] = frame.joints_for(frame.pos + [0, 0, 0.05], lock)
    actions = helpers.random_actions(2, seed=4)
    for _ in range(30):
        r = env.step(next(actions))
        assert np.abs(env.qvel[:, 26:29]).max() < 1e3 and not r.episode["unstable"].any()


def test_instability_ends_only_that_episode(make_env) -> None:
    helpers.check_instability_ends_only_that_episode(make_env, i=1, dof=3, value=np.inf)


def test_recordable_env(make_env) -> None:
    env = make_env(3)
    r, rec = helpers.recorded_step(env)
    assert rec["qpos"] == pytest.approx(r.observation[:, J["hand_qpos"]], abs=1e-6)
    assert rec["object_axis"] == pytest.approx(r.observation[:, J["obj_rot"]], abs=1e-6)
    assert rec["object_pos"] == pytest.approx(r.observation[:, J["obj_pos"]], abs=1e-6)
    helpers.check_recorded_reward(rec, REWARD_TERMS, PAPER.weights, r.reward, abs=1e-4)
    ep = env.episode_record()
    assert all(v.shape == (3,) for v in ep.values())
    assert {"goal_rot_0", "goal_rot_1", "goal_axis_2", "rsi", "rsi_distance"} <= set(ep)
