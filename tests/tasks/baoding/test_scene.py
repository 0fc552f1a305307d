"""The scene: MyoHand palm up with the legacy adjustments, balls, targets, consistent DR."""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest

from curriculum_rl_tasks.baoding import scene as bm
from curriculum_rl_tasks.baoding.params import START_ANGLE
from curriculum_rl_tasks.myohand import hand_spec
from tests.tasks.helpers import check_back_to, check_matches_a_fresh_compile


@pytest.fixture(scope="module")
def scene() -> bm.BaodingScene:
    return bm.compile_baoding()


def palm_up_data(scene: bm.BaodingScene) -> mujoco.MjData:
    d = mujoco.MjData(scene.model)
    d.qpos[: hand_spec.NUM_JOINTS] = hand_spec.palm_up_qpos()
    mujoco.mj_kinematics(scene.model, d)
    return d


def test_sizes_names_and_options(scene: bm.BaodingScene) -> None:
    m = scene.model
    assert (m.nq, m.nv, m.nu, m.na) == (37, 35, 39, 39)
    assert m.opt.timestep == pytest.approx(0.0025)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    assert tuple(m.joint(j).name for j in range(23)) == hand_spec.JOINT_NAMES
    assert tuple(m.actuator(a).name for a in range(39)) == hand_spec.ACTUATOR_NAMES
    assert all(m.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE)
    # Hand joints first, then the two free balls.
    assert list(scene.ball_qpos) == [23, 30] and list(scene.ball_qvel) == [23, 29]
    assert m.joint(hand_spec.JOINT_NAMES[0]).range == pytest.approx([-1.5708, 1.5708])


def test_balls(scene: bm.BaodingScene) -> None:
    m = scene.model
    for g, b in zip(scene.ball_geom, scene.ball_body, strict=True):
        assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert m.geom_size[g, 0] == pytest.approx(0.022)
        assert m.geom_condim[g] == 4
        assert m.geom_friction[g] == pytest.approx([1.0, 0.005, 1e-4])
        assert m.body_mass[b] == pytest.approx(0.043)
        # The legacy compiler's inertia floor applies to the balls too.
        assert m.body_inertia[b] == pytest.approx([1e-4] * 3)
    # Legacy world start positions (the hand is placed like the legacy one).
    assert scene.ball_start == pytest.approx(np.array(bm.LEGACY_BALL_START), abs=1e-5)


def test_palm_up_and_legacy_placement(scene: bm.BaodingScene) -> None:
    m, d = scene.model, palm_up_data(scene)
    ulna = m.body("ulna_r").id
    assert d.xpos[ulna] == pytest.approx(hand_spec.LEGACY_ULNA_POS, abs=1e-5)
    assert d.xquat[ulna] == pytest.approx(hand_spec.LEGACY_ULNA_QUAT, abs=1e-6)
    # Palm up: the trapezium's local -z (towards the palm side, where the targets sit at z=-0.02)
    # points up in the world at the start pose.
    rot = d.xmat[scene.trapezium].reshape(3, 3)
    assert -rot[2, 2] > 0.98


def test_targets_start_on_the_balls(scene: bm.BaodingScene) -> None:
    d = palm_up_data(scene)
    rot, pos = d.xmat[scene.trapezium].reshape(3, 3), d.xpos[scene.trapezium]
    local = bm.target_local(np.array([START_ANGLE, START_ANGLE - math.pi]), 0.025, 0.028)
    targets = pos + local @ rot.T
    dist = np.linalg.norm(targets - scene.ball_start, axis=1)
    # MyoSuite's numbers: 1.3 cm and 1.0 cm, inside the 1.5 cm success radius.
    assert dist == pytest.approx([0.0129, 0.0104], abs=5e-4)


def test_balls_settle_into_the_palm(scene: bm.BaodingScene) -> None:
    m = scene.model
    d = palm_up_data(scene)
    # Balls start a few mm above the hand's collision capsules...
    for g in scene.ball_geom:
        gap = min(
            mujoco.mj_geomDistance(m, d, int(g), h, 0.05, None)
            for h in range(m.ngeom)
            if m.geom_contype[h] and m.geom_bodyid[h] not in (0, *scene.ball_body)
        )
        assert 0.0 < gap < 0.006
    # ...and, with the muscles at rest, are both touching the hand after 0.1 s.
    mujoco.mj_step(m, d, 40)
    mujoco.mj_forward(m, d)
    touching = set()
    for c in d.contact[: d.ncon]:
        for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if a in scene.ball_geom and m.geom_bodyid[b] not in scene.ball_body:
                touching.add(int(a))
    assert touching == set(int(g) for g in scene.ball_geom)


def test_legacy_hand_adjustments(scene: bm.BaodingScene) -> None:
    m = scene.model
    bare = hand_spec.compile_spec(hand_spec.build_hand_spec(hand_spec.MYOSIM))
    lunate = m.body("lunate_r").id
    # Phantom lunate mass: the two pruned wrap cylinders (density 1000).
    phantom = math.pi * (0.008**2 + 0.007**2) * 0.04 * 1000.0
    assert m.body_mass[lunate] - bare.body_mass[bare.body("lunate_r").id] == pytest.approx(
        phantom, rel=1e-6
    )
    assert m.body_mass[lunate] == pytest.approx(0.163758, abs=1e-5)  # the legacy model's
    assert m.body_inertia[m.body("radius_r").id] == pytest.approx(
        [4.4118e-4, 4.1509e-4, 1e-4], rel=1e-3
    )
    assert m.jnt_range[m.joint("cmc_flexion_r").id] == pytest.approx([-0.5, 0.78])
    # Legacy collision set: hand skins collide with everything, incl. each other.
    hand = [
        g
        for g in range(m.ngeom)
        if m.geom_contype[g] and m.geom_bodyid[g] not in (0, *scene.ball_body)
    ]
    assert len(hand) == 27  # MyoSuite's 27 "skin" geoms
    assert all(m.geom_conaffinity[g] == 1 for g in hand)
    assert all(m.geom_solimp[g] == pytest.approx(hand_spec.LEGACY_SKIN_SOLIMP) for g in hand)
    assert m.npair == 0
    # Site pruning keeps what tendons use and the fingertips.
    assert m.nsite < bare.nsite and m.site("IFtip_r").id >= 0


def test_palm_only_collision_mode() -> None:
    spec = hand_spec.build_hand_spec(
        hand_spec.HandOptions(collision="palm", legacy_placement=False)
    )
    m = hand_spec.compile_spec(spec)
    names = {m.geom(g).name for g in range(m.ngeom) if m.geom_contype[g] and m.geom_bodyid[g]}
    assert names == set(hand_spec.PALM_SKIN_GEOMS)


def test_randomised_ball_matches_a_fresh_compile(scene: bm.BaodingScene) -> None:
    values = [(0.019, 0.21, (0.9, 0.0045, 9e-5)), (0.024, 0.031, (1.15, 0.0058, 1.1e-4))]
    changed = copy.deepcopy(scene.model)
    for ball, (radius, mass, friction) in enumerate(values):
        bm.set_ball_physics(changed, scene, ball, radius, mass, friction)
    spec = bm.build_baoding_spec()
    for name, (radius, mass, friction) in zip(bm.BALL_NAMES, values, strict=True):
        geom = spec.geom(name)
        geom.size = [radius, 0.0, 0.0]
        geom.mass = mass
        geom.friction = list(friction)
    check_matches_a_fresh_compile(changed, spec)
    # And back to nominal restores the original model exactly.
    for ball in range(2):
        bm.set_ball_physics(changed, scene, ball, 0.022, 0.043, (1.0, 0.005, 1e-4))
    check_back_to(changed, scene.model)
