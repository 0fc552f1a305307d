"""The scene of an object task: a task object built into the MyoHand, and its compiled indices.

MyoSuite's object tasks (the 2022 die of ``reorient``, the pen of ``pen``) hang one rigid object,
the body ``Object``, on six joints in MyoSuite's order -- slides ``OBJTx``, ``OBJTy``, ``OBJTz``,
then hinges ``OBJRx``, ``OBJRy``, ``OBJRz``, all along the object body's own axes and through its
origin (:func:`add_object_joints`) -- give its geoms MuJoCo's default contact parameters
(:func:`set_contact_defaults`) and place it and its goal display, the mocap body ``target``, in
MyoSuite's legacy world with the hand (:func:`object_task_spec`, :func:`place_with_hand`). Their
episodes start open, palm up at pro-supination -1.5 (:func:`start_qpos`). :class:`ObjectScene`
holds the compiled model and the indices every object task's env needs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import mujoco
import numpy as np

from curriculum_rl_tasks.myohand import hand_spec
from curriculum_rl_tasks.myohand.clearance import contact_geoms
from curriculum_rl_tasks.myohand.object_frame import ObjectFrame

# The object's joints, in qpos order (slides along the body's x, y, z, then hinges about them).
OBJECT_JOINTS = ("OBJTx", "OBJTy", "OBJTz", "OBJRx", "OBJRy", "OBJRz")
# Pronation-supination of the start pose of MyoSuite's die and pen tasks (Baoding uses -1.57).
START_PRO_SUP = -1.5
# MyoSuite's names of the object body and of its goal display.
OBJECT_BODY = "Object"
TARGET_BODY = "target"

SceneT = TypeVar("SceneT", bound="ObjectScene")


def start_qpos() -> np.ndarray:
    """The 23 hand joint angles of the object tasks' start pose: open hand, palm up."""
    q = np.zeros(hand_spec.NUM_JOINTS)
    q[0] = START_PRO_SUP
    return q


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


def place_with_hand(
    spec: mujoco.MjSpec, hand: hand_spec.HandOptions, pos: np.ndarray, target_pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World positions of an object and its goal display for the hand ``spec`` is built with.

    Both are given in MyoSuite's legacy world (``pos``, ``target_pos``). A hand not placed like
    the legacy one (``hand.legacy_placement`` false) carries them along: the object moves with
    the ``trapezium_r`` bone at the start pose (:func:`hand_spec.legacy_world_transform`), the
    goal by the same translation, and both keep their world orientation.
    """
    if hand.legacy_placement:
        return pos, target_pos
    rot, shift = hand_spec.legacy_world_transform(hand_spec.compile_spec(spec), start_qpos())
    moved = rot @ pos + shift
    return moved, target_pos + moved - pos


def object_task_spec(
    hand: hand_spec.HandOptions,
    timestep: float,
    legacy_pos: Sequence[float],
    legacy_target_pos: Sequence[float],
) -> tuple[mujoco.MjSpec, np.ndarray, np.ndarray]:
    """``(spec, pos, target_pos)``: the hand built with ``hand`` at ``timestep``, and the world
    positions of the object and its goal display given in MyoSuite's legacy world
    (:func:`place_with_hand`)."""
    spec = hand_spec.build_hand_spec(hand)
    spec.option.timestep = timestep
    pos, target_pos = place_with_hand(spec, hand, np.array(legacy_pos), np.array(legacy_target_pos))
    return spec, pos, target_pos


def add_object_body(spec: mujoco.MjSpec, pos: np.ndarray) -> mujoco.MjsBody:
    """The object body :data:`OBJECT_BODY` at world ``pos`` (its joints and geoms to be added)."""
    body = spec.worldbody.add_body()
    body.name = OBJECT_BODY
    body.pos = pos
    return body


def add_goal_body(spec: mujoco.MjSpec, pos: np.ndarray) -> mujoco.MjsBody:
    """The goal display :data:`TARGET_BODY` at world ``pos``.

    MyoSuite turns (and moves) a static body; this one is a mocap body, so each env's goal lives
    in its own ``MjData`` (``mocap_pos``/``mocap_quat``) and never needs a model write.
    """
    target = spec.worldbody.add_body()
    target.name = TARGET_BODY
    target.pos = pos
    target.mocap = True
    return target


@dataclass(frozen=True)
class ObjectScene:
    """A compiled object-task model and the indices every object task's env needs.

    Attributes:
        model: the compiled model (copy it per env before changing it).
        body: the object body id.
        geoms: the object's collision geoms.
        qpos_adr, qvel_adr: first qpos/qvel address of the object's six joints.
        frame: the object's world pose at zero joint values (its default start).
        target_body, target_mocap: the goal display body and its mocap index.
        hand_geoms: the hand's collidable geoms.
        start_gap: the object's smallest distance to the hand at the default start (m;
            negative = it starts touching).
    """

    model: mujoco.MjModel
    body: int
    geoms: np.ndarray
    qpos_adr: int
    qvel_adr: int
    frame: ObjectFrame
    target_body: int
    target_mocap: int
    hand_geoms: np.ndarray
    start_gap: float

    @classmethod
    def of_model(cls: type[SceneT], model: mujoco.MjModel, **extra: Any) -> SceneT:
        """The scene of a compiled model with the bodies :data:`OBJECT_BODY` and
        :data:`TARGET_BODY`; a subclass's own fields come in ``extra``."""
        body = model.body(OBJECT_BODY).id
        target = model.body(TARGET_BODY).id
        geoms, hand_geoms, start_gap = contact_geoms(model, body, target, start_qpos())
        jnt = model.body_jntadr[body]
        return cls(
            model=model,
            body=body,
            geoms=geoms,
            qpos_adr=int(model.jnt_qposadr[jnt]),
            qvel_adr=int(model.jnt_dofadr[jnt]),
            frame=ObjectFrame.of_body(model, body),
            target_body=target,
            target_mocap=int(model.body_mocapid[target]),
            hand_geoms=hand_geoms,
            start_gap=start_gap,
            **extra,
        )
