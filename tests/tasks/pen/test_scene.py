"""The pen scene: the hand_pen recipe's pen, eps ball and goal pen."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from curriculum_rl_tasks.myohand import hand_spec, object_scene
from curriculum_rl_tasks.myohand.object_scene import ObjectScene
from curriculum_rl_tasks.pen import scene as pm
from tests.tasks.helpers import offset_in_trapezium


@pytest.fixture(scope="module")
def scene() -> ObjectScene:
    return pm.compile_pen()


def test_sizes_names_and_options(scene: ObjectScene) -> None:
    m = scene.model
    assert (m.nq, m.nv, m.nu, m.na, m.nmocap) == (29, 29, 39, 39, 1)  # MyoSuite: 29/29
    assert m.opt.timestep == pytest.approx(0.002)
    assert tuple(m.joint(j).name for j in range(23)) == hand_spec.JOINT_NAMES
    assert tuple(m.joint(j).name for j in range(23, 29)) == object_scene.OBJECT_JOINTS
    assert not m.jnt_limited[23:29].any()
    assert not m.dof_damping[23:29].any()
    assert m.dof_armature[26:29] == pytest.approx([pm.HINGE_ARMATURE] * 3)


def test_pen(scene: ObjectScene) -> None:
    m, b = scene.model, scene.body
    assert m.body_pos[b] == pytest.approx(pm.LEGACY_PEN_POS)
    axis = scene.frame.rot[:, 2]
    assert axis == pytest.approx([math.sin(1.27), 0.0, math.cos(1.27)])
    # Barrel (density 1500) plus the visual cap, end and clip (density 1000) all count.
    barrel = 1500 * math.pi * 0.015**2 * 0.13
    parts = 1000 * (
        math.pi * 0.017**2 * 0.04 + math.pi * 0.013**2 * 0.004 + 8 * 0.004 * 0.006 * 0.03
    )
    assert m.body_mass[b] == pytest.approx(barrel + parts, rel=1e-9)
    assert len(scene.geoms) == 1
    g = int(scene.geoms[0])
    assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
    assert m.geom_size[g, :2] == pytest.approx([0.015, 0.065])
    assert m.geom_condim[g] == 4 and m.geom_friction[g] == pytest.approx([1.0, 0.005, 1e-4])
    top, bottom = m.site("object_top").id, m.site("object_bottom").id
    assert m.site_pos[top] == pytest.approx([0, 0, 0.065]) and m.site_pos[bottom] == pytest.approx(
        [0, 0, -0.065]
    )
    assert m.site_pos[m.site("eps_ball").id] == pytest.approx(pm.LEGACY_PEN_POS)
    # The pen starts just above the palm (it drops ~3 mm onto it).
    assert 0.0 < scene.start_gap < 0.005


def test_goal_pen_never_collides(scene: ObjectScene) -> None:
    m = scene.model
    t = scene.target_body
    assert m.body_mocapid[t] == scene.target_mocap == 0
    assert m.body_pos[t] == pytest.approx(pm.LEGACY_TARGET_POS)
    goal_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == t]
    assert len(goal_geoms) == 4 and not m.geom_contype[goal_geoms].any()
    assert not m.geom_conaffinity[goal_geoms].any()


def test_pen_follows_a_hand_not_placed_like_the_legacy_one(scene: ObjectScene) -> None:
    moved = pm.compile_pen(hand_spec.HandOptions(legacy_placement=False))
    rel = [offset_in_trapezium(sc) for sc in (scene, moved)]
    for sc in (scene, moved):
        assert sc.model.site_pos[sc.model.site("eps_ball").id] == pytest.approx(sc.frame.pos)
    assert np.linalg.norm(moved.frame.pos - scene.frame.pos) > 0.03
    assert rel[1] == pytest.approx(rel[0], abs=1e-6)
    assert moved.frame.rot == pytest.approx(scene.frame.rot)
