"""The die scene: legacy die facts, the goal mocap, and consistent die randomisation."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from curriculum_rl_tasks.myohand import hand_spec, object_scene
from curriculum_rl_tasks.reorient import scene as rm
from tests.tasks.helpers import check_back_to, check_matches_a_fresh_compile, offset_in_trapezium


@pytest.fixture(scope="module")
def scene() -> rm.DieScene:
    return rm.compile_die()


def test_sizes_names_and_options(scene: rm.DieScene) -> None:
    m = scene.model
    assert (m.nq, m.nv, m.nu, m.na, m.nmocap) == (29, 29, 39, 39, 1)  # MyoSuite: nq/nv 29/29
    assert m.opt.timestep == pytest.approx(0.002)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert tuple(m.joint(j).name for j in range(23)) == hand_spec.JOINT_NAMES
    assert tuple(m.joint(j).name for j in range(23, 29)) == object_scene.OBJECT_JOINTS
    assert (scene.qpos_adr, scene.qvel_adr) == (23, 23)
    for j in range(23, 26):  # slides: limited +-0.25, damping 0.001
        assert m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE and m.jnt_limited[j]
        assert m.jnt_range[j] == pytest.approx([-0.25, 0.25])
    for j in range(26, 29):
        assert m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and not m.jnt_limited[j]
    assert m.dof_damping[23:29] == pytest.approx([0.001] * 6)
    assert m.dof_armature[23:26] == pytest.approx([0.0] * 3)
    assert m.dof_armature[26:29] == pytest.approx([rm.HINGE_ARMATURE] * 3)


def test_die(scene: rm.DieScene) -> None:
    m, b = scene.model, scene.body
    assert m.body_pos[b] == pytest.approx(rm.LEGACY_DIE_POS)
    assert m.body_quat[b] == pytest.approx([1, 0, 0, 0])
    assert m.body_mass[b] == pytest.approx(0.108)
    # 6.48e-5 specified; the legacy compiler's boundinertia floors it at 1e-4.
    assert m.body_inertia[b] == pytest.approx([1e-4] * 3)
    assert m.body_ipos[b] == pytest.approx([0, 0, 0])
    kinds = m.geom_type[scene.geoms]
    assert (kinds == mujoco.mjtGeom.mjGEOM_CAPSULE).sum() == 12
    assert (kinds == mujoco.mjtGeom.mjGEOM_BOX).sum() == 3
    g = scene.geoms
    assert (m.geom_contype[g] == 1).all() and (m.geom_conaffinity[g] == 1).all()
    assert (m.geom_condim[g] == 3).all()
    assert m.geom_friction[g] == pytest.approx(np.tile([1.0, 0.005, 1e-4], (15, 1)))
    assert m.geom_solimp[g] == pytest.approx(np.tile([0.9, 0.95, 0.001, 0.5, 2.0], (15, 1)))
    edges = g[kinds == mujoco.mjtGeom.mjGEOM_CAPSULE]
    assert m.geom_size[edges, :2] == pytest.approx(np.tile([0.005, 0.0235], (12, 1)))
    assert np.abs(m.geom_pos[edges]).max(axis=1) == pytest.approx([0.0235] * 12)
    boxes = g[kinds == mujoco.mjtGeom.mjGEOM_BOX]
    assert sorted(map(tuple, m.geom_size[boxes])) == sorted(map(tuple, rm.BOX_HALF_SIZES))


def test_goal_mocap_and_start(scene: rm.DieScene) -> None:
    m = scene.model
    t = scene.target_body
    assert m.body_mocapid[t] == scene.target_mocap == 0
    assert m.body_pos[t] == pytest.approx(rm.LEGACY_TARGET_POS)
    assert scene.goal_offset == pytest.approx([-0.1, 0.0, 0.0])
    assert m.geom_contype[scene.target_geom] == m.geom_conaffinity[scene.target_geom] == 0
    # The die starts resting on the thumb (as in the legacy XML: 0.15 mm overlap).
    assert -0.001 < scene.start_gap < 0.001
    assert len(scene.hand_geoms) == 27


def test_randomised_die_matches_a_fresh_compile(scene: rm.DieScene) -> None:
    for size, mass, friction in (
        (0.007, 0.25, (0.9, 0.0045, 9e-5)),
        (-0.0065, 0.05, (1.15, 0.0058, 1.1e-4)),
    ):
        changed = copy.deepcopy(scene.model)
        rm.set_die_physics(changed, scene, size, mass, friction)
        spec = rm.build_die_spec(size_change=size, mass=mass)
        for geom in spec.geoms:
            if geom.name.startswith("die_"):
                geom.friction = list(friction)
        check_matches_a_fresh_compile(changed, spec)
    # MyoSuite 3.0.0 scales the explicit inertia with the mass (then the floor applies).
    assert changed.body_inertia[scene.body] == pytest.approx([1e-4] * 3)
    heavy = copy.deepcopy(scene.model)
    rm.set_die_physics(heavy, scene, 0.0, 0.25, (1.0, 0.005, 1e-4))
    assert heavy.body_inertia[scene.body] == pytest.approx([6.48e-5 * 0.25 / 0.108] * 3)
    # And back to nominal restores the original model exactly.
    rm.set_die_physics(changed, scene, 0.0, 0.108, (1.0, 0.005, 1e-4))
    check_back_to(changed, scene.model)


def test_die_follows_a_hand_not_placed_like_the_legacy_one(scene: rm.DieScene) -> None:
    moved = rm.compile_die(hand_spec.HandOptions(legacy_placement=False))
    rel = [offset_in_trapezium(sc) for sc in (scene, moved)]
    for sc in (scene, moved):
        assert sc.goal_offset == pytest.approx([-0.1, 0.0, 0.0])
    assert np.linalg.norm(moved.frame.pos - scene.frame.pos) > 0.03  # the hand moved...
    assert rel[1] == pytest.approx(rel[0], abs=1e-6)  # ...and the die with it (translated)
    assert moved.frame.rot == pytest.approx(np.eye(3))
