"""The object tasks' shared geometry (curriculum_rl_tasks.myohand: rotations, object_frame,
object_scene): MyoSuite's Euler convention, slerp, and the closed-form object pose against MuJoCo's
kinematics."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from curriculum_rl_tasks.myohand import object_frame, object_scene, rotations


def test_euler_convention_is_intrinsic_xyz() -> None:
    rng = np.random.default_rng(0)
    angles = rng.uniform(-math.pi, math.pi, (50, 3))
    angles[:, 1] /= 2.0  # the principal range of the middle angle
    want = Rotation.from_euler("XYZ", angles).as_matrix()  # scipy: capitals = intrinsic
    assert rotations.euler_to_mat(angles) == pytest.approx(want, abs=1e-12)
    assert rotations.mat_to_euler(want) == pytest.approx(angles, abs=1e-9)
    for e in angles[:5]:  # MuJoCo's own "xyz" (intrinsic) sequence
        q = np.zeros(4)
        mujoco.mju_euler2Quat(q, e, "xyz")
        assert rotations.quat_to_mat(q) == pytest.approx(rotations.euler_to_mat(e), abs=1e-12)
    # MyoSuite's mat2euler at gimbal lock: a = 0, c takes the rotation about the common axis.
    lock = rotations.euler_to_mat(np.array([0.4, math.pi / 2, 0.3]))
    assert rotations.mat_to_euler(lock) == pytest.approx([0.0, math.pi / 2, 0.7], abs=1e-6)


def test_three_hinges_are_the_euler_rotation() -> None:
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body()
    body.pos = [0.1, -0.2, 0.3]
    body.quat = rotations.mat_to_quat(rotations.euler_to_mat(np.array([0.2, 1.1, -0.4])))
    object_scene.add_object_joints(body, slide_range=0.5, hinge_armature=1e-6)
    geom = body.add_geom()
    geom.size = [0.01, 0.0, 0.0]
    model = spec.compile()
    data = mujoco.MjData(model)
    frame = object_frame.ObjectFrame.of_body(model, 1)
    rng = np.random.default_rng(1)
    for q in rng.uniform(-3.0, 3.0, (10, 6)) * [0.1, 0.1, 0.1, 1, 1, 1]:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        pos, rot = frame.pose(q)
        assert pos == pytest.approx(data.xpos[1], abs=1e-12)
        assert rot == pytest.approx(data.xmat[1].reshape(3, 3), abs=1e-12)
        assert frame.axis(q) == pytest.approx(rot[:, 2], abs=1e-12)
        assert frame.joints_for(pos, rot)[:3] == pytest.approx(q[:3], abs=1e-12)
        back = frame.pose(frame.joints_for(pos, rot))[1]
        assert back == pytest.approx(rot, abs=1e-12)  # the same rotation (principal angles)


def test_fast_euler_of_an_aligned_body_equals_the_matrix_round_trip() -> None:
    frame = object_frame.ObjectFrame(np.array([0.1, 0.2, 0.3]), np.eye(3))
    assert (
        frame.aligned
        and not object_frame.ObjectFrame(np.zeros(3), rotations.euler_to_mat([0, 1, 0])).aligned
    )
    rng = np.random.default_rng(2)
    q = rng.uniform(-9.0, 9.0, (4000, 6))
    q[:20, 4] = math.pi / 2 + 2 * math.pi * rng.integers(-2, 3, 20)  # gimbal lock, +pi/2
    q[20:40, 4] = -math.pi / 2  # and -pi/2
    q[40:60, 4] = 3 * math.pi / 4  # |b| > pi/2: the other Euler triple
    want = rotations.mat_to_euler(frame.pose(q)[1])
    got = frame.euler(q)
    assert np.abs((got - want + math.pi) % (2 * math.pi) - math.pi).max() < 1e-12
    assert frame.position(q) == pytest.approx(frame.pose(q)[0], abs=1e-15)


def test_one_env_float_poses_are_the_array_poses_bit_for_bit() -> None:
    aligned = object_frame.ObjectFrame(np.array([0.1, 0.2, 0.3]), np.eye(3))
    turned = object_frame.ObjectFrame(
        np.array([0.0, -0.1, 0.2]), rotations.euler_to_mat([0.3, 1, 0])
    )
    rng = np.random.default_rng(3)
    q = rng.uniform(-9.0, 9.0, (3000, 6))
    q[:20, 4] = math.pi / 2 + 2 * math.pi * rng.integers(-2, 3, 20)  # gimbal lock, +pi/2
    q[20:40, 4] = -math.pi / 2  # and -pi/2
    q[40:60, 4] = 3 * math.pi / 4  # |b| > pi/2: the other Euler triple
    for frame in (aligned, turned):
        pos, axis, euler = frame.position(q), frame.axis(q), frame.euler(q)
        for k, row in enumerate(q.tolist()):  # each row alone, as the one-env step has it
            assert np.array(frame.position_floats(row)).tobytes() == pos[k].tobytes(), k
            assert np.array(frame.axis_floats(row)).tobytes() == axis[k].tobytes(), k
            assert np.array(frame.euler_floats(row)).tobytes() == euler[k].tobytes(), k


def test_slerp() -> None:
    r0 = rotations.euler_to_mat(np.array([0.1, -0.2, 0.3]))
    r1 = rotations.euler_to_mat(np.array([1.0, 0.5, -1.2]))
    assert rotations.slerp(r0, r1, 0.0) == pytest.approx(r0, abs=1e-12)
    assert rotations.slerp(r0, r1, 1.0) == pytest.approx(r1, abs=1e-12)
    whole = rotations.rotation_angle(r0, r1)
    for t in (0.25, 0.5, 0.9):
        mid = rotations.slerp(r0, r1, t)
        assert rotations.rotation_angle(r0, mid) == pytest.approx(t * whole, abs=1e-9)
        assert rotations.rotation_angle(mid, r1) == pytest.approx((1 - t) * whole, abs=1e-9)
    assert rotations.slerp(r0, r0, 0.5) == pytest.approx(r0, abs=1e-12)


def test_start_pose() -> None:
    q = object_scene.start_qpos()
    assert q.shape == (23,) and q[0] == -1.5 and not q[1:].any()
