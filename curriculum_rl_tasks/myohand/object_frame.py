"""The closed-form pose of an object hanging on MyoSuite's six object joints.

The object joints (:data:`~curriculum_rl_tasks.myohand.object_scene.OBJECT_JOINTS`) are slides
along the object body's own x, y, z, then hinges about them, all through its origin. Three hinges
in a row on one body compose to exactly ``Rx(a) Ry(b) Rz(c)`` of their angles (MyoSuite's Euler
convention, :mod:`~curriculum_rl_tasks.myohand.rotations`), so :class:`ObjectFrame` gives the
object's world pose from its six joint values without ``mj_kinematics``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from curriculum_rl.envs.rowops import column_stack, rotate_rows
from curriculum_rl_tasks.myohand.rotations import (
    EULER_EPS,
    euler_to_mat,
    mat_to_euler,
    quat_to_mat,
    wrap_angle,
)


@dataclass(frozen=True)
class ObjectFrame:
    """The object body's world pose at zero joint values, and poses as functions of the joints.

    With slides ``t`` and hinge angles ``e`` (the six joint values in the object joints' order)
    the body sits at ``pos + rot t`` with orientation ``rot euler_to_mat(e)``.

    Attributes:
        pos: ``[3]`` world position of the body origin at zero joint values.
        rot: ``[3, 3]`` its world orientation there.
        pos_floats, rot_floats: the same as Python floats (``rot`` row-major), for the one-env
            methods (``*_floats``).
    """

    pos: np.ndarray
    rot: np.ndarray
    # Whether ``rot`` is the identity (an axis-aligned body: faster Euler angles).
    aligned: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "aligned", bool(np.array_equal(self.rot, np.eye(3))))
        object.__setattr__(self, "pos_floats", self.pos.tolist())
        object.__setattr__(self, "rot_floats", self.rot.ravel().tolist())

    @classmethod
    def of_body(cls, model: mujoco.MjModel, body: int) -> ObjectFrame:
        """The frame of a body that is a child of the world."""
        if model.body_parentid[body] != 0:
            raise ValueError("the object body must be a child of the world body")
        return cls(model.body_pos[body].copy(), quat_to_mat(model.body_quat[body]))

    def pose(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions ``[..., 3]`` and orientations ``[..., 3, 3]`` for joints ``[..., 6]``."""
        q = np.asarray(joints, dtype=np.float64)
        pos = self.pos + q[..., :3] @ self.rot.T
        return pos, self.rot @ euler_to_mat(q[..., 3:6])

    def position(self, joints: np.ndarray) -> np.ndarray:
        """World positions ``[..., 3]`` of the body origin for joints ``[..., 6]``."""
        q = np.asarray(joints, dtype=np.float64)
        if self.aligned:
            return self.pos + q[..., :3]
        return self.pos + rotate_rows(q[..., :3], self.rot)

    def axis(self, joints: np.ndarray, k: int = 2) -> np.ndarray:
        """World direction ``[..., 3]`` of the body's local axis ``k`` for joints ``[..., 6]``."""
        q = np.asarray(joints, dtype=np.float64)
        sa, sb = np.sin(q[..., 3]), np.sin(q[..., 4])
        ca, cb = np.cos(q[..., 3]), np.cos(q[..., 4])
        if k != 2:
            return self.pose(q)[1][..., :, k]
        local = column_stack(sb, -sa * cb, ca * cb)  # column 2 of Rx(a) Ry(b) Rz(c)
        return rotate_rows(local, self.rot)

    def position_floats(self, joints: list[float]) -> list[float]:
        """:meth:`position` of one env's six joint values, on Python floats (the same
        numbers)."""
        p, t = self.pos_floats, joints
        if self.aligned:
            return [p[0] + t[0], p[1] + t[1], p[2] + t[2]]
        return _rotated(p, self.rot_floats, t[0], t[1], t[2])

    def axis_floats(self, joints: list[float]) -> list[float]:
        """:meth:`axis` (of local axis 2) for one env's six joint values, on Python floats."""
        sa, sb = math.sin(joints[3]), math.sin(joints[4])
        ca, cb = math.cos(joints[3]), math.cos(joints[4])
        return _rotated(None, self.rot_floats, sb, -sa * cb, ca * cb)

    def euler_floats(self, joints: list[float]) -> list[float]:
        """:meth:`euler` of one env's six joint values, on Python floats (the same numbers)."""
        if not self.aligned:
            return self.euler(np.array(joints)).tolist()
        a, b, c = joints[3], _wrap(joints[4]), joints[5]
        if abs(b) > 0.5 * math.pi:
            a, c = a + math.pi, c + math.pi
            b = math.copysign(math.pi, b) - b
        if abs(math.cos(b)) <= EULER_EPS:  # gimbal lock (b != 0 here, so its sign is +-1)
            c = c + math.copysign(1.0, b) * a
            a = 0.0
        return [_wrap(a), b, _wrap(c)]

    def euler(self, joints: np.ndarray) -> np.ndarray:
        """World orientation as Euler angles ``[..., 3]`` (:func:`mat_to_euler`) for ``[..., 6]``.

        For an axis-aligned body (``rot`` the identity) the hinge angles already are Euler
        angles of the orientation; they are only brought into :func:`mat_to_euler`'s principal
        ranges (``b`` into [-pi/2, pi/2] by ``(a, b, c) -> (a + pi, pi - b, c + pi)``, then ``a``
        and ``c`` wrapped, and at gimbal lock ``a = 0`` with ``c`` taking the whole turn), which
        equals the matrix round trip to rounding with a fraction of its array operations.
        """
        q = np.asarray(joints, dtype=np.float64)
        if not self.aligned:
            return mat_to_euler(self.pose(q)[1])
        a, b, c = q[..., 3], wrap_angle(q[..., 4]), q[..., 5]
        flip = np.abs(b) > 0.5 * np.pi
        if flip.any():
            a = np.where(flip, a + np.pi, a)
            c = np.where(flip, c + np.pi, c)
            b = np.where(flip, np.copysign(np.pi, b) - b, b)
        out = np.empty(q.shape[:-1] + (3,))
        out[..., 1] = b
        lock = np.abs(np.cos(b)) <= EULER_EPS
        if lock.any():  # Rx(a) Ry(+-pi/2) Rz(c) = Ry(+-pi/2) Rz(c +- a)
            c = np.where(lock, c + np.sign(b) * a, c)
            a = np.where(lock, 0.0, a)
        out[..., 0] = wrap_angle(a)
        out[..., 2] = wrap_angle(c)
        return out

    def joints_for(self, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """The six joint values placing the body at world ``pos`` with orientation ``rot``."""
        out = np.empty(6)
        out[:3] = self.rot.T @ (np.asarray(pos) - self.pos)
        out[3:] = mat_to_euler(self.rot.T @ np.asarray(rot))
        return out


def _rotated(
    origin: list[float] | None, rot: list[float], x: float, y: float, z: float
) -> list[float]:
    """``origin + rot (x, y, z)`` (``rot`` row-major, 9 floats) as :func:`rotate_rows` sums it:
    each row's three products left to right, then the origin."""
    out = [x * rot[0] + y * rot[1] + z * rot[2]]
    out.append(x * rot[3] + y * rot[4] + z * rot[5])
    out.append(x * rot[6] + y * rot[7] + z * rot[8])
    if origin is not None:
        out = [o + v for o, v in zip(origin, out, strict=True)]
    return out


def _wrap(angle: float) -> float:
    """:func:`wrap_angle` of one float (Python's ``%`` is numpy's ``remainder``)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
