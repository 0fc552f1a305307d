"""Rotations in MyoSuite's Euler convention, and the quaternion maths on them.

MyoSuite's object tasks give orientations as intrinsic x-y'-z'' Euler angles (scipy ``"XYZ"``,
the convention of MyoSuite's ``euler2quat``/``mat2euler``): ``R = Rx(a) Ry(b) Rz(c)``. Here:
conversions between those angles, rotation matrices and quaternions (w, x, y, z), the shortest-arc
interpolation :func:`slerp` and the angle between two rotations (:func:`rotation_angle`).
"""

from __future__ import annotations

import mujoco
import numpy as np

# MyoSuite's gimbal-lock threshold of mat2euler (4 float32 epsilons).
EULER_EPS = 4.0 * float(np.finfo(np.float32).eps)


def euler_to_mat(euler: np.ndarray) -> np.ndarray:
    """``[..., 3, 3]`` rotation ``Rx(a) Ry(b) Rz(c)`` of intrinsic x-y'-z'' angles ``[..., 3]``."""
    e = np.asarray(euler, dtype=np.float64)
    sa, sb, sc = np.sin(e[..., 0]), np.sin(e[..., 1]), np.sin(e[..., 2])
    ca, cb, cc = np.cos(e[..., 0]), np.cos(e[..., 1]), np.cos(e[..., 2])
    out = np.empty((*e.shape[:-1], 3, 3))
    out[..., 0, 0] = cb * cc
    out[..., 0, 1] = -cb * sc
    out[..., 0, 2] = sb
    out[..., 1, 0] = ca * sc + sa * sb * cc
    out[..., 1, 1] = ca * cc - sa * sb * sc
    out[..., 1, 2] = -sa * cb
    out[..., 2, 0] = sa * sc - ca * sb * cc
    out[..., 2, 1] = sa * cc + ca * sb * sc
    out[..., 2, 2] = ca * cb
    return out


def mat_to_euler(mat: np.ndarray) -> np.ndarray:
    """Intrinsic x-y'-z'' angles ``[..., 3]`` of rotations ``[..., 3, 3]`` (MyoSuite's mat2euler).

    ``a, c`` in ``(-pi, pi]``, ``b`` in ``[-pi/2, pi/2]``; at gimbal lock (``|cos b|`` below
    :data:`EULER_EPS`) ``a = 0`` and ``c`` takes the whole rotation about the common axis.
    """
    r = np.asarray(mat, dtype=np.float64)
    cy = np.sqrt(r[..., 2, 2] ** 2 + r[..., 1, 2] ** 2)
    regular = cy > EULER_EPS
    out = np.empty(r.shape[:-1])
    out[..., 0] = np.where(regular, np.arctan2(-r[..., 1, 2], r[..., 2, 2]), 0.0)
    out[..., 1] = np.arctan2(r[..., 0, 2], cy)
    out[..., 2] = np.where(
        regular, np.arctan2(-r[..., 0, 1], r[..., 0, 0]), np.arctan2(r[..., 1, 0], r[..., 1, 1])
    )
    return out


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return np.remainder(angle + np.pi, 2.0 * np.pi) - np.pi


def mat_to_quat(mat: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of one rotation matrix."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat, dtype=np.float64).ravel())
    return q


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    """The rotation matrix of one quaternion (normalised first)."""
    q = np.asarray(quat, dtype=np.float64)
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, q / np.linalg.norm(q))
    return out.reshape(3, 3)


def slerp(r0: np.ndarray, r1: np.ndarray, t: float) -> np.ndarray:
    """The rotation ``t`` of the way from ``r0`` to ``r1`` along the shortest arc (3x3 each)."""
    q0, q1 = mat_to_quat(r0), mat_to_quat(r1)
    dot = float(q0 @ q1)
    if dot < 0.0:  # the same rotation, the shorter way round
        q1, dot = -q1, -dot
    if dot > 1.0 - 1e-12:
        q = q0 + t * (q1 - q0)
    else:
        theta = np.arccos(min(dot, 1.0))
        q = (np.sin((1.0 - t) * theta) * q0 + np.sin(t * theta) * q1) / np.sin(theta)
    return quat_to_mat(q)


def rotation_angle(r0: np.ndarray, r1: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation taking ``r0`` to ``r1`` (``[..., 3, 3]`` each)."""
    trace = np.einsum("...ij,...ij->...", r0, r1)
    return np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0))
