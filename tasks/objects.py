"""Shared pieces of the MyoHand object tasks: ``reorient`` (the 2022 die) and ``pen`` (pen twirl).

Both tasks put one rigid object on MyoSuite's legacy hand (:mod:`curriculum_rl_tasks.myohand`)
and ask for a goal orientation. The object hangs on six joints in MyoSuite's order -- slides
``OBJTx``, ``OBJTy``, ``OBJTz``, then hinges ``OBJRx``, ``OBJRy``, ``OBJRz``, all along the object
body's own axes and through its origin -- which this module turns into closed-form geometry:

* rotations in MyoSuite's Euler convention, intrinsic x-y'-z'' (scipy ``"XYZ"``, the convention of
  MyoSuite's ``euler2quat``/``mat2euler``): ``R = Rx(a) Ry(b) Rz(c)``. Three hinges in a row on
  one body compose to exactly that rotation of their angles, so :class:`ObjectFrame` gives the
  object's world pose from its six joint values without ``mj_kinematics``;
* :func:`slerp`, for reference-state initialisation (RSI) partway between the default start and
  the goal, and :func:`lift_clear_of_hand`, which raises an object placed that way until it no
  longer intersects the hand any more than the default start does;
* scene building: the object's joints and contact parameters, its placement with the hand
  (:func:`place_with_hand`) and its and the hand's collision geoms (:func:`contact_geoms`);
* :func:`start_qpos` (MyoSuite's object tasks start open, palm up at pro-supination -1.5) and
  :func:`read_muscles` (the ``proprio`` observation block: muscle length, velocity and force at
  the post-step state).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from curriculum_rl.envs.rowops import column_stack, rotate_rows
from curriculum_rl_tasks import myohand

# The object's joints, in qpos order (slides along the body's x, y, z, then hinges about them).
OBJECT_JOINTS = ("OBJTx", "OBJTy", "OBJTz", "OBJRx", "OBJRy", "OBJRz")
# Pronation-supination of the start pose of MyoSuite's die and pen tasks (Baoding uses -1.57).
START_PRO_SUP = -1.5
# MyoSuite's gimbal-lock threshold of mat2euler (4 float32 epsilons).
EULER_EPS = 4.0 * float(np.finfo(np.float32).eps)


def start_qpos() -> np.ndarray:
    """The 23 hand joint angles of the object tasks' start pose: open hand, palm up."""
    q = np.zeros(myohand.NUM_JOINTS)
    q[0] = START_PRO_SUP
    return q


# --------------------------------------------------------------------------------- rotations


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


def _wrap(angle: np.ndarray) -> np.ndarray:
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


# ---------------------------------------------------------------------------- the object


def add_object_joints(
    body: mujoco.MjsBody,
    slide_range: float | None = None,
    damping: float = 0.0,
    hinge_armature: float = 0.0,
) -> None:
    """Add the six object joints (:data:`OBJECT_JOINTS`) to ``body``.

    Args:
        body: the object body (its joints are created in qpos order).
        slide_range: the slides are limited to ``[-r, r]`` (m); ``None`` leaves them unlimited.
            The hinges are always unlimited.
        damping: viscous damping of all six joints.
        hinge_armature: armature (kg m^2) of the three hinges. Three hinges in a row are Euler
            angles: at gimbal lock (middle angle +-pi/2) their mass matrix is singular and the
            outer two angles' rates diverge. A small armature keeps it regular.
    """
    for k, name in enumerate(OBJECT_JOINTS):
        joint = body.add_joint()
        joint.name = name
        joint.type = mujoco.mjtJoint.mjJNT_SLIDE if k < 3 else mujoco.mjtJoint.mjJNT_HINGE
        joint.axis = np.eye(3)[k % 3]
        joint.pos = [0.0, 0.0, 0.0]
        joint.damping = [damping, 0.0, 0.0]
        joint.armature = hinge_armature if k >= 3 else 0.0
        joint.stiffness = [0.0, 0.0, 0.0]
        joint.frictionloss = 0.0
        if k < 3 and slide_range is not None:
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [-slide_range, slide_range]
        else:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE


def set_contact_defaults(geom: mujoco.MjsGeom, collides: bool, condim: int = 3) -> None:
    """Give a task geom MuJoCo's default contact parameters explicitly.

    Task geoms must not inherit whatever the hand spec's default class holds, so everything
    contact-related is written: ``contype``/``conaffinity`` (1/1 or 0/0), ``condim``, friction
    (1, 0.005, 1e-4), solref (0.02, 1), solimp (0.9, 0.95, 0.001, 0.5, 2), margin and gap 0.
    """
    geom.contype = geom.conaffinity = 1 if collides else 0
    geom.condim = condim
    geom.friction = [1.0, 0.005, 0.0001]
    geom.solref = [0.02, 1.0]
    geom.solimp = [0.9, 0.95, 0.001, 0.5, 2.0]
    geom.margin = 0.0
    geom.gap = 0.0
    geom.priority = 0


@dataclass(frozen=True)
class ObjectFrame:
    """The object body's world pose at zero joint values, and poses as functions of the joints.

    With slides ``t`` and hinge angles ``e`` (the six joint values, :data:`OBJECT_JOINTS`
    order) the body sits at ``pos + rot t`` with orientation ``rot euler_to_mat(e)``.

    Attributes:
        pos: ``[3]`` world position of the body origin at zero joint values.
        rot: ``[3, 3]`` its world orientation there.
    """

    pos: np.ndarray
    rot: np.ndarray
    # Whether ``rot`` is the identity (an axis-aligned body: faster Euler angles).
    aligned: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "aligned", bool(np.array_equal(self.rot, np.eye(3))))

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
        a, b, c = q[..., 3], _wrap(q[..., 4]), q[..., 5]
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
        out[..., 0] = _wrap(a)
        out[..., 2] = _wrap(c)
        return out

    def joints_for(self, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """The six joint values placing the body at world ``pos`` with orientation ``rot``."""
        out = np.empty(6)
        out[:3] = self.rot.T @ (np.asarray(pos) - self.pos)
        out[3:] = mat_to_euler(self.rot.T @ np.asarray(rot))
        return out


def place_with_hand(
    spec: mujoco.MjSpec, hand: myohand.HandOptions, pos: np.ndarray, target_pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World positions of an object and its goal display for the hand ``spec`` is built with.

    Both are given in MyoSuite's legacy world (``pos``, ``target_pos``). A hand not placed like
    the legacy one (``hand.legacy_placement`` false) carries them along: the object moves with
    the ``trapezium_r`` bone at the start pose (:func:`myohand.legacy_world_transform`), the
    goal by the same translation, and both keep their world orientation.
    """
    if hand.legacy_placement:
        return pos, target_pos
    rot, shift = myohand.legacy_world_transform(myohand.compile_spec(spec), start_qpos())
    moved = rot @ pos + shift
    return moved, target_pos + moved - pos


def contact_geoms(
    model: mujoco.MjModel, body: int, target: int
) -> tuple[np.ndarray, np.ndarray, float]:
    """``(object geoms, hand geoms, start gap)`` of an object ``body`` beside a goal ``target``.

    The hand geoms are every other collidable geom off the world body; the start gap is the
    object's smallest distance (m; negative = touching) to them at the start pose, resolved up
    to 5 cm.
    """
    geoms = collision_geoms_of(model, {body})
    hand_geoms = collision_geoms_of(model, set(range(1, model.nbody)) - {body, target})
    data = mujoco.MjData(model)
    data.qpos[: myohand.NUM_JOINTS] = start_qpos()
    mujoco.mj_kinematics(model, data)
    return geoms, hand_geoms, float(min_distance(model, data, geoms, hand_geoms, reach=0.05))


def collision_geoms_of(model: mujoco.MjModel, bodies: set[int]) -> np.ndarray:
    """Ids of the collidable geoms (nonzero contype or conaffinity) on ``bodies``."""
    return np.array(
        [
            g
            for g in range(model.ngeom)
            if (model.geom_contype[g] or model.geom_conaffinity[g])
            and model.geom_bodyid[g] in bodies
        ],
        dtype=np.int64,
    )


def min_distance(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    object_geoms: np.ndarray,
    other_geoms: np.ndarray,
    reach: float = 0.01,
) -> float:
    """Smallest signed distance between ``object_geoms`` and ``other_geoms`` (``data``'s poses).

    Only distances below ``reach`` are resolved: pairs whose bounding spheres are farther apart
    are skipped, and ``reach`` is returned when no pair is closer.
    """
    po, ro = data.geom_xpos[object_geoms], model.geom_rbound[object_geoms]
    ph, rh = data.geom_xpos[other_geoms], model.geom_rbound[other_geoms]
    diff = po[:, None] - ph[None]
    gap = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff)) - ro[:, None] - rh[None]
    a, b = np.nonzero(gap < reach)
    pairs = zip(object_geoms[a].tolist(), other_geoms[b].tolist(), strict=True)
    return min(
        (mujoco.mj_geomDistance(model, data, ga, gb, reach, None) for ga, gb in pairs),
        default=reach,
    )


def lift_clear_of_hand(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    qpos_adr: int,
    frame: ObjectFrame,
    object_geoms: np.ndarray,
    hand_geoms: np.ndarray,
    clearance: float,
    step: float = 0.002,
    max_lift: float = 0.15,
) -> float:
    """Raise the object (world +z) until it is ``clearance`` or more from every hand geom.

    The object's slide joints are moved, so its orientation is kept. Each round lifts by the
    missing distance (at least ``step``): exact when the nearest hand geom is right below, and
    a few rounds when it touches from the side. ``data`` must hold the kinematics of the current
    pose; it is left updated (``mj_kinematics``).

    Returns:
        The lift applied (m): 0 when the object already was clear.
    """
    world_up = frame.rot.T @ np.array([0.0, 0.0, 1.0])  # +z in the slide coordinates
    lifted = 0.0
    while lifted < max_lift:
        gap = min_distance(model, data, object_geoms, hand_geoms, reach=clearance)
        if gap >= clearance - 1e-9:
            break
        dz = max(clearance - gap, step)
        data.qpos[qpos_adr : qpos_adr + 3] += dz * world_up
        lifted += dz
        mujoco.mj_kinematics(model, data)
    return lifted


@dataclass(frozen=True)
class BvhRefit:
    """Recomputes the AABBs of one body's BVH after its geoms change size or offset.

    The tree (which geoms each node holds) is kept: right for geoms that grow or shrink
    together, as a randomised object's do. Leaves get the geom's box in the body frame
    (``pos + R c``, half sizes ``|R| h``; the geoms' orientations must not change), inner nodes
    the union of their children, level by level from the deepest, all vectorised.
    """

    leaf_nodes: np.ndarray
    leaf_geoms: np.ndarray
    leaf_rot: np.ndarray  # [k, 3, 3] the leaf geoms' orientations in the body frame
    levels: tuple[
        tuple[np.ndarray, np.ndarray, np.ndarray], ...
    ]  # (nodes, left, right) deepest first

    @classmethod
    def of_body(cls, model: mujoco.MjModel, body: int) -> BvhRefit:
        start, count = int(model.body_bvhadr[body]), int(model.body_bvhnum[body])
        if count == 0:  # no colliding geoms, no tree
            empty = np.zeros(0, dtype=np.int64)
            return cls(empty, empty, np.zeros((0, 3, 3)), ())
        nodes = np.arange(start, start + count)
        child = model.bvh_child[nodes]
        leaf = (child[:, 0] < 0) & (child[:, 1] < 0)
        if not ((child[~leaf] >= 0).all()):
            raise ValueError("expected every inner BVH node to have two children")
        geoms = model.bvh_nodeid[nodes[leaf]]
        rot = np.stack([quat_to_mat(model.geom_quat[g]) for g in geoms])
        depth = model.bvh_depth[nodes]
        levels = []
        for level in sorted(set(depth[~leaf].tolist()), reverse=True):
            sel = ~leaf & (depth == level)
            levels.append((nodes[sel], start + child[sel, 0], start + child[sel, 1]))
        return cls(nodes[leaf], geoms, rot, tuple(levels))

    def apply(self, model: mujoco.MjModel) -> None:
        """Refit ``model``'s BVH nodes of the body from its current geom sizes and offsets."""
        g = self.leaf_geoms
        if g.size == 0:
            return
        aabb = model.geom_aabb[g]
        box = model.bvh_aabb
        box[self.leaf_nodes, :3] = model.geom_pos[g] + np.einsum(
            "kij,kj->ki", self.leaf_rot, aabb[:, :3]
        )
        box[self.leaf_nodes, 3:] = np.einsum("kij,kj->ki", np.abs(self.leaf_rot), aabb[:, 3:])
        for nodes, left, right in self.levels:
            lo = np.minimum(box[left, :3] - box[left, 3:], box[right, :3] - box[right, 3:])
            hi = np.maximum(box[left, :3] + box[left, 3:], box[right, :3] + box[right, 3:])
            box[nodes, :3] = 0.5 * (lo + hi)
            box[nodes, 3:] = 0.5 * (hi - lo)


def read_muscles(
    model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray, after_step1: bool = False
) -> None:
    """Muscle lengths (m), velocities (m/s) and forces (N) at ``data``'s state into ``out[3, nu]``.

    Recomputes the position, tendon, transmission and velocity stages, since the values
    ``mj_step`` leaves behind are one substep old -- unless ``after_step1`` (``mj_step1`` ran on
    the current state, as after ``MujocoBatch``'s split step) -- and then the actuation stage.
    """
    if not after_step1:
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_tendon(model, data)
        mujoco.mj_transmission(model, data)
        mujoco.mj_fwdVelocity(model, data)
    mujoco.mj_fwdActuation(model, data)
    out[0] = data.actuator_length
    out[1] = data.actuator_velocity
    out[2] = data.actuator_force


def scale(u: float | np.ndarray, bounds: tuple[float, float]) -> float | np.ndarray:
    """``U(lo, hi)`` from ``U(0, 1)`` draw(s) ``u``; exactly ``lo`` when ``lo == hi``."""
    lo, hi = bounds
    if lo == hi:
        return lo if np.ndim(u) == 0 else np.full(np.shape(u), float(lo))
    return lo + (hi - lo) * u
