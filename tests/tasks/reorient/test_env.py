"""ReorientEnv semantics: layout, goals, RSI, reward, solved/drop, metrics, seeding, DR, faults."""

from __future__ import annotations

import copy
import dataclasses
import math

import mujoco
import numpy as np
import pytest

from curriculum_rl_tasks.myohand import clearance, object_scene, rotations
from curriculum_rl_tasks.myohand.object_env import RSI_CLEARANCE
from curriculum_rl_tasks.reorient import scene as rm
from curriculum_rl_tasks.reorient.env import OBS_LAYOUT
from curriculum_rl_tasks.reorient.params import (
    MYOSUITE_P1,
    MYOSUITE_P2,
    PAPER,
    REWARD_TERMS,
)
from tests.tasks import helpers

from .conftest import HOLD, J

DT = 0.01


def test_protocol(make_env) -> None:
    stats = ("success", "effort", "final_pos_dist", "final_rot_dist")
    assert helpers.check_protocol(make_env, 102, 150, DT, stats).frame_skip == 5


def test_observation_layout_is_myosuites() -> None:
    assert [(k, s.start, s.stop) for k, s in J.items()] == [
        ("hand_qpos", 0, 22), ("hand_qvel_dt", 22, 45), ("obj_pos", 45, 48),
        ("goal_pos", 48, 51), ("pos_err", 51, 54), ("obj_rot", 54, 57), ("goal_rot", 57, 60),
        ("rot_err", 60, 63), ("act", 63, 102),
    ]  # fmt: skip
    proprio = OBS_LAYOUT["proprio"]
    assert proprio["muscle_force"] == slice(78, 117) and proprio["act"] == slice(135, 174)


def _check_layout(env, obs: np.ndarray, i: int) -> None:  # noqa: ANN001
    """Every slice of env ``i``'s observation against an independent read of its MjData."""
    m, d = env.sim.models[i], copy.copy(env.sim.datas[i])
    mujoco.mj_kinematics(m, d)
    o = obs[i].astype(np.float64)
    die, goal = m.site("object_o").id, m.site("target_o").id
    assert o[J["hand_qpos"]] == pytest.approx(d.qpos[:22], abs=1e-6)
    assert o[J["hand_qvel_dt"]] == pytest.approx(d.qvel[:23] * DT, rel=1e-5, abs=1e-7)
    assert o[J["obj_pos"]] == pytest.approx(d.site_xpos[die], abs=1e-6)
    assert o[J["goal_pos"]] == pytest.approx(d.site_xpos[goal], abs=1e-6)
    offset = np.array(rm.LEGACY_TARGET_POS) - rm.LEGACY_DIE_POS
    assert o[J["pos_err"]] == pytest.approx(d.site_xpos[goal] - d.site_xpos[die] - offset, abs=1e-6)
    obj_rot = rotations.mat_to_euler(d.site_xmat[die].reshape(3, 3))
    goal_rot = rotations.mat_to_euler(d.site_xmat[goal].reshape(3, 3))
    assert o[J["obj_rot"]] == pytest.approx(obj_rot, abs=1e-5)
    assert o[J["goal_rot"]] == pytest.approx(goal_rot, abs=1e-5)
    assert o[J["rot_err"]] == pytest.approx(goal_rot - obj_rot, abs=1e-5)
    assert o[J["act"]] == pytest.approx(d.act, abs=1e-6)


def test_observation_matches_the_simulator(make_env) -> None:
    _, obs = helpers.check_observation_rows(make_env(2, MYOSUITE_P1), _check_layout, 6)
    assert obs[:, J["act"]].min() > 0.0 and np.abs(obs[:, J["obj_rot"]]).max() > 1e-3


def test_reset_state(make_env) -> None:
    env = make_env(3)
    obs = env.reset()
    assert obs[:, J["hand_qpos"]] == pytest.approx(np.tile(object_scene.start_qpos()[:22], (3, 1)))
    assert obs[:, J["obj_pos"]] == pytest.approx(np.tile(rm.LEGACY_DIE_POS, (3, 1)), abs=1e-7)
    assert obs[:, J["obj_rot"]] == pytest.approx(np.zeros((3, 3)))
    for key in ("hand_qvel_dt", "act", "pos_err"):  # the reference task's goal is at the start
        assert not obs[:, J[key]].any()
    assert obs[:, J["rot_err"]] == pytest.approx(obs[:, J["goal_rot"]])


def test_proprio_variant(make_env) -> None:
    env, obs = helpers.proprio_observation(make_env)
    assert env.observation_size == 174
    layout = OBS_LAYOUT["proprio"]
    d = helpers.check_muscle_state(env, obs, 1)
    assert obs[1, layout["obj_pos"]] == pytest.approx(
        d.site_xpos[env.sim.models[1].site("object_o").id], abs=1e-6
    )


def test_action_mapping_is_baodings(make_env) -> None:
    helpers.check_action_mappings(make_env)


@pytest.mark.parametrize("preset", [PAPER, MYOSUITE_P1, MYOSUITE_P2])
def test_goal_sampling_ranges(make_env, preset) -> None:  # noqa: ANN001
    env = make_env(8, preset, seed=5)
    offsets, angles = [], []
    for _ in range(5):
        obs = env.reset()
        offsets.append(obs[:, J["goal_pos"]] - np.asarray(rm.LEGACY_TARGET_POS))
        raw = env.episode_record()
        angles.append(np.stack([raw[f"goal_rot_{k}"] for k in range(3)], 1))
        # The goal orientation is exactly the drawn angles' rotation; the obs shows its angles.
        drawn = np.array(
            [rotations.mat_to_euler(rotations.euler_to_mat(e)) for e in env.goal_euler]
        )
        assert env.goal_euler == pytest.approx(drawn)
        assert rotations.euler_to_mat(env.goal_euler) == pytest.approx(env.goal_mat)
        assert obs[:, J["goal_rot"]] == pytest.approx(env.goal_euler, abs=1e-6)
    offset, angle = np.concatenate(offsets), np.concatenate(angles)
    lo, hi = preset.goal_pos
    assert (offset >= lo - 1e-6).all() and (offset <= hi + 1e-6).all()
    if hi > lo:
        assert offset.max() - offset.min() > 0.8 * (hi - lo)
    else:
        assert offset == pytest.approx(np.zeros_like(offset), abs=1e-6)
    lo, hi = preset.goal_rot
    if hi <= math.pi / 2:  # inside the principal range, mat2euler returns the draws themselves
        assert (angle >= lo - 1e-9).all() and (angle <= hi + 1e-9).all()
        assert angle.max() - angle.min() > 0.8 * (hi - lo)
    else:  # wider draws come back as the principal angles of the same rotation
        assert np.abs(angle[:, 1]).max() <= math.pi / 2 + 1e-9
        assert np.abs(angle).max() > 2.5


def test_rsi_interpolates_between_goal_and_start(make_env) -> None:
    # Distance 1: exactly the default start.
    env = make_env(3, dataclasses.replace(PAPER, rsi_probability=1.0, rsi_distance=(1.0, 1.0)))
    env.reset()
    assert env.qpos[:, 23:29] == pytest.approx(np.zeros((3, 6)), abs=1e-12)
    assert env.rsi.all() and not env.start_lift.any()
    # Distance 0 (the hold): on the goal orientation, raised at most until clear of the hand.
    env = make_env(16, HOLD, seed=2)
    obs = env.reset()
    assert np.abs(obs[:, J["rot_err"]]).max() < 1e-6
    lift = env.start_lift
    assert env.qpos[:, 23:26] == pytest.approx(
        np.column_stack([np.zeros((16, 2)), lift]), abs=1e-12
    )
    assert lift.max() > 0.0 and lift.max() < 0.05
    scene = env.scene
    for i in range(16):
        m, d = env.sim.models[i], copy.copy(env.sim.datas[i])
        mujoco.mj_kinematics(m, d)
        gap = clearance.min_distance(m, d, scene.geoms, scene.hand_geoms, reach=0.01)
        assert gap >= min(RSI_CLEARANCE, scene.start_gap) - 1e-9
    # In between: the remaining rotation is the drawn fraction of the whole one.
    env = make_env(16, dataclasses.replace(PAPER, rsi_probability=1.0), seed=3)
    env.reset()
    q = np.stack([env.sim.datas[i].qpos[23:29] for i in range(16)])
    rot = env.scene.frame.pose(q)[1]
    left = rotations.rotation_angle(rot, env.goal_mat)
    whole = rotations.rotation_angle(np.tile(np.eye(3), (16, 1, 1)), env.goal_mat)
    assert left == pytest.approx(env.rsi_distance * whole, abs=1e-9)
    assert 0.0 < env.rsi_distance.min() and env.rsi_distance.max() < 1.0


def test_reward_terms_and_weights(make_env) -> None:
    env = make_env(4, dataclasses.replace(MYOSUITE_P1, weight_pos_dist_diff=3.0, weight_bonus=0.5))
    for prev, r in helpers.steps_until_an_end(env, 8):
        obs = r.observation
        pos = np.linalg.norm(obs[:, J["pos_err"]], axis=1)
        rot = np.linalg.norm(obs[:, J["rot_err"]], axis=1)
        prev_pos = np.linalg.norm(prev[:, J["pos_err"]], axis=1)
        prev_rot = np.linalg.norm(prev[:, J["rot_err"]], axis=1)
        t = {name: env.terms[:, k] for k, name in enumerate(REWARD_TERMS)}
        assert t["pos_dist"] == pytest.approx(-pos, abs=1e-6)
        assert t["rot_dist"] == pytest.approx(-rot, abs=1e-5)
        assert t["pos_dist_diff"] == pytest.approx(prev_pos - pos, abs=1e-6)
        assert t["rot_dist_diff"] == pytest.approx(prev_rot - rot, abs=1e-5)
        assert t["alive"] == pytest.approx((pos <= 0.2).astype(float))
        solved = (pos < 0.025) & (rot < 0.262) & (pos <= 0.2)
        assert t["solved"] == pytest.approx(solved.astype(float))
        assert t["bonus"] == pytest.approx((pos < 0.05) + (pos < 0.025).astype(float))
        act = obs[:, J["act"]]
        assert t["act_reg"] == pytest.approx(-np.linalg.norm(act, axis=1) / 39, abs=1e-6)
        weights = np.array(env.params[0].weights)
        assert weights[:4].tolist() == [100.0, 1.0, 3.0, 0.0] and weights[6] == 0.5
        assert r.reward == pytest.approx(env.terms @ weights, rel=1e-5, abs=1e-5)


def test_drop_terminates(make_env) -> None:
    env = make_env(2)
    env.reset()
    env.sim.datas[0].qpos[25] = -0.21  # die 21 cm below its goal
    r = env.step(np.zeros((2, 39)))
    assert r.terminated.tolist() == [True, False] and not r.truncated.any()
    assert r.episode["final_pos_dist"][0] > 0.2
    t = dict(zip(REWARD_TERMS, env.terms[0], strict=True))
    assert t["alive"] == 0.0 and t["penalty"] == -1.0 and t["solved"] == 0.0


def test_hold_is_solved_and_success_needs_six_steps(make_env) -> None:
    env = make_env(4, dataclasses.replace(HOLD, drop_threshold=1e9))
    env.reset()
    steps = 0
    while True:
        r = env.step(np.full((4, 39), -1.0))  # muscles at rest
        steps += 1
        if steps == 1:  # on the goal: solved at once, where the die was not lifted
            solved = env.terms[:, REWARD_TERMS.index("solved")]
            assert solved[env.start_lift < 0.005].all()
        if steps == 5:
            assert not r.episode["success"].any()  # > 5 solved steps needed
        if r.truncated.all():
            break
    assert steps == 150
    sf = r.episode["solved_fraction"]
    assert sf == pytest.approx(env.solved_steps / 150)
    assert r.episode["success"] == pytest.approx((env.solved_steps > 5).astype(float))
    assert sf.max() > 0.05


def test_solved_fraction_counts_dropped_steps_unsolved(make_env) -> None:
    env = make_env(2, HOLD)
    env.reset()
    solved = np.zeros(2)
    actions = helpers.random_actions(2, seed=3)
    for _ in range(150):
        running = ~env.done
        r = env.step(next(actions))
        solved += env.terms[:, REWARD_TERMS.index("solved")] * running
        if (r.terminated | r.truncated).all():
            break
    assert r.terminated.all()  # random muscles drop the die early
    assert (r.episode["episode_length"] < 150).all()
    assert r.episode["solved_fraction"] == pytest.approx(solved / 150)  # Equation 1, T = 150
    assert solved.max() > 0


def test_done_envs_stay_frozen(make_env) -> None:
    # drop_threshold 1e-6: both dice drop at once.
    helpers.check_done_envs_stay_frozen(
        make_env(2, dataclasses.replace(PAPER, drop_threshold=1e-6))
    )


def test_seeding_is_deterministic(make_env) -> None:
    # Same seed -> same rollout and other seed -> other rollout: test_contract.py.
    params = dataclasses.replace(MYOSUITE_P2, rsi_probability=0.5)
    helpers.check_seeding_beyond_the_contract(make_env, params, 3)


def test_die_randomisation_is_consistent(make_env) -> None:
    env = make_env(2, MYOSUITE_P2, seed=1)
    env.reset()
    for i in range(2):
        m = env.sim.models[i]
        assert m is not env.sim.base_model  # a private copy
        size, mass, *friction = env.die_physics[i]
        assert abs(size) <= 0.007 and 0.05 <= mass <= 0.25
        assert (np.abs(np.array(friction) - (1.0, 0.005, 1e-4)) <= (0.2, 0.001, 2e-5)).all()
        want = copy.deepcopy(env.scene.model)
        rm.set_die_physics(want, env.scene, size, mass, friction)
        for field in ("geom_size", "geom_pos", "geom_rbound", "geom_aabb", "geom_friction",
                      "body_mass", "body_inertia", "dof_M0", "bvh_aabb"):  # fmt: skip
            assert np.array_equal(getattr(m, field), getattr(want, field)), field
    rec = env.episode_record()
    assert rec["mass"] == pytest.approx(env.die_physics[:, 1])
    # Nominal-physics envs share the base model.
    nominal = make_env(2, PAPER)
    nominal.reset()
    assert all(m is nominal.sim.base_model for m in nominal.sim.models)


def test_instability_ends_only_that_episode(make_env) -> None:
    helpers.check_instability_ends_only_that_episode(make_env)


def test_recordable_env(make_env) -> None:
    env = make_env(3, MYOSUITE_P2)
    r, rec = helpers.recorded_step(env)
    assert rec["qpos"].shape == (3, 23) and rec["ctrl"].shape == (3, 39)
    assert rec["qpos"][:, :22] == pytest.approx(r.observation[:, J["hand_qpos"]], abs=1e-6)
    assert rec["muscle_act"] == pytest.approx(r.observation[:, J["act"]], abs=1e-6)
    assert rec["object_pos"] == pytest.approx(r.observation[:, J["obj_pos"]], abs=1e-6)
    assert rec["object_rot"] == pytest.approx(r.observation[:, J["obj_rot"]], abs=1e-5)
    helpers.check_recorded_reward(rec, REWARD_TERMS, MYOSUITE_P2.weights, r.reward, abs=1e-4)
    ep = env.episode_record()
    assert all(v.shape == (3,) for v in ep.values())
    assert {"goal_rot_0", "goal_pos_2", "rsi_distance", "size_change", "friction_2"} <= set(ep)
