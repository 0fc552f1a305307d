"""The die scene: the MyoHand palm up, a 6 cm die on six joints, and a goal die for display.

Scene facts (MyoSuite 3.0.0's ``myohand_die.xml`` unless stated):

* timestep 0.002 s (the legacy hand assets' option; Euler, Newton solver as the hand's defaults);
* the die body ``Object`` at the legacy world position (-0.240, -0.535, 1.46), axis-aligned,
  explicit inertial: mass 0.108 kg at the centre, diagonal inertia 6.48e-5 (a 6 cm solid cube),
  which the legacy compiler's ``boundinertia`` floors to 1e-4 (so does the default hand build);
* collision geometry (MuJoCo's default contact parameters: condim 3, friction (1, 0.005, 1e-4),
  solref (0.02, 1), solimp (0.9, 0.95, 0.001)): twelve edge capsules of radius 5 mm whose
  segments run along the cube's edges at +-0.0235 m (half length 0.0235), and three crossed
  boxes of half sizes (0.0284, 0.0236, 0.0236) and permutations -- a rounded 5.7 cm cube;
* joints ``OBJTx/y/z`` (slides, limited to +-0.25 m) and ``OBJRx/y/z`` (unlimited hinges), all
  with damping 0.001, so the die's orientation is ``Rx Ry Rz`` of the hinge angles; the hinges
  get a small armature (1e-6 by default, MyoSuite: 0) against the Euler angles' gimbal lock;
* the goal die ``target`` 10 cm to the -x side, (-0.340, -0.535, 1.46): a 2.6 cm half-size
  translucent box that never collides. MyoSuite moves a static body; here it is a mocap body,
  so each env's goal lives in its own ``MjData`` (``mocap_pos``/``mocap_quat``) and never needs a
  model write. The task compares the die with the goal *minus* that 10 cm display offset.

With a hand not placed like the legacy one (``hand_legacy_placement=False``) the die and goal are
moved with the hand (translated along with the ``trapezium_r`` bone at the start pose), keeping
their world orientation.

Per-env die randomisation (:func:`set_die_physics`, MyoSuite's P2 ranges) writes size, mass and
friction plus everything the compiler and ``mj_setConst`` derive from them, in closed form: geom
sizes and offsets, bounding spheres and boxes, the body's BVH, ``dof_length``, the scaled
inertia, ``dof_M0``, ``dof_invweight0``, ``body_invweight0``, subtree masses, ``stat.meaninertia``
and ``stat.meanmass``. The result equals a model compiled from scratch with those values
(tested), except ``stat.meansize``/``extent``, which only scale visualisation.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from curriculum_rl_tasks.myohand import hand_spec, object_scene
from curriculum_rl_tasks.myohand.clearance import collision_geoms_of
from curriculum_rl_tasks.myohand.object_scene import ObjectScene
from curriculum_rl_tasks.myohand.refit import BvhRefit, set_body_mass
from curriculum_rl_tasks.reorient.params import NOMINAL_FRICTION, NOMINAL_MASS

TIMESTEP = 0.002
LEGACY_DIE_POS = (-0.240, -0.535, 1.46)
LEGACY_TARGET_POS = (-0.340, -0.535, 1.46)
# Edge capsules: segment offset from the centre (= their half length) and radius (m).
EDGE_OFFSET = 0.0235
EDGE_RADIUS = 0.005
BOX_HALF_SIZES = ((0.0284, 0.0236, 0.0236), (0.0236, 0.0284, 0.0236), (0.0236, 0.0236, 0.0284))
# The die's specified principal inertia (kg m^2) at the nominal mass, before any floor.
SPECIFIED_INERTIA = 6.48e-5
TARGET_HALF_SIZE = 0.026
SLIDE_RANGE = 0.25
JOINT_DAMPING = 0.001
# Default armature of the die's hinges (MyoSuite: 0; see ReorientEnvConfig).
HINGE_ARMATURE = 1e-6
_DIE_RGBA = (1.0, 1.0, 1.0, 1.0)
_TARGET_RGBA = (0.2, 0.9, 0.2, 0.3)


@dataclass(frozen=True)
class DieScene(ObjectScene):
    """The compiled die model: the indices of every object scene (:class:`ObjectScene`; the
    object's geoms are the die's 15 collision geoms, 12 edge capsules, then 3 boxes) and what
    :func:`set_die_physics` needs.

    Attributes:
        target_geom: the goal die's geom.
        goal_offset: ``[3]`` display offset of the goal from the die (target minus die start).
        hinge_armature: the armature of the die's hinges.
        inertia_floor: the principal-inertia floor of the build (0 = none).
        mass_floor: the mass floor of the build (0 = none).
        geom_pos0, geom_size0: ``[15, 3]`` nominal offsets and sizes of the die geoms.
        xipos0: ``[nbody, 3]`` body centres of mass at qpos0 (for the world's subtree COM).
        die_bvh, target_bvh: refits of the die's and the goal die's BVH after a size change.
    """

    target_geom: int
    goal_offset: np.ndarray
    hinge_armature: float
    inertia_floor: float
    mass_floor: float
    geom_pos0: np.ndarray
    geom_size0: np.ndarray
    xipos0: np.ndarray
    die_bvh: BvhRefit
    target_bvh: BvhRefit


def specified_inertia(mass: float) -> float:
    """The die's principal inertia before flooring: the nominal one scaled with the mass.

    (MyoSuite 3.0.0 keeps an explicit inertia's shape and scales it with the body mass when it
    randomises the mass.)
    """
    return SPECIFIED_INERTIA * float(mass) / NOMINAL_MASS


def _edges(offset: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The 12 edge segments (x-, then y-, then z-parallel) of a cube with edges at +-offset."""
    out = []
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        for s1 in (-1.0, 1.0):
            for s2 in (-1.0, 1.0):
                a, b = np.zeros(3), np.zeros(3)
                a[others[0]] = b[others[0]] = s1 * offset
                a[others[1]] = b[others[1]] = s2 * offset
                a[axis], b[axis] = -offset, offset
                out.append((a, b))
    return out


def build_die_spec(
    hand: hand_spec.HandOptions = hand_spec.LEGACY,
    hinge_armature: float = HINGE_ARMATURE,
    size_change: float = 0.0,
    mass: float = NOMINAL_MASS,
) -> mujoco.MjSpec:
    """The uncompiled scene: hand, die (``size_change``/``mass`` as a randomised die) and goal.

    ``hinge_armature`` is the armature of the die's hinges (see ``ReorientEnvConfig``).
    """
    spec, die_pos, target_pos = object_scene.object_task_spec(
        hand, TIMESTEP, LEGACY_DIE_POS, LEGACY_TARGET_POS
    )

    die = object_scene.add_object_body(spec, die_pos)
    die.mass = mass
    die.inertia = [specified_inertia(mass)] * 3
    die.ipos = [0.0, 0.0, 0.0]
    die.iquat = [1.0, 0.0, 0.0, 0.0]
    die.explicitinertial = True
    object_scene.add_object_joints(
        die, slide_range=SLIDE_RANGE, damping=JOINT_DAMPING, hinge_armature=hinge_armature
    )
    for k, (a, b) in enumerate(_edges(EDGE_OFFSET + size_change)):
        geom = die.add_geom()
        geom.name = f"die_edge{k}"
        geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        geom.fromto = np.concatenate([a, b])
        geom.size = [EDGE_RADIUS, 0.0, 0.0]
        object_scene.set_contact_defaults(geom, collides=True)
        geom.group = 2
        geom.rgba = list(_DIE_RGBA)
    for k, half in enumerate(BOX_HALF_SIZES):
        geom = die.add_geom()
        geom.name = f"die_box{k}"
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = [h + size_change for h in half]
        object_scene.set_contact_defaults(geom, collides=True)
        geom.group = 2
        geom.rgba = list(_DIE_RGBA)
    site = die.add_site()
    site.name = "object_o"
    site.size = [0.005, 0.005, 0.005]
    site.rgba = [0.8, 0.8, 0.8, 0.8]
    site.group = 4
    for k, name in enumerate(("object_x", "object_y", "object_z")):  # axis markers
        s = die.add_site()
        s.name = name
        s.pos = 0.028 * np.eye(3)[k]
        s.size = [0.005, 0.005, 0.005]
        s.rgba = list(0.2 + 0.6 * np.eye(3)[k]) + [0.8]
        s.group = 4

    target = object_scene.add_goal_body(spec, target_pos)
    geom = target.add_geom()
    geom.name = "target_die"
    geom.type = mujoco.mjtGeom.mjGEOM_BOX
    geom.size = [TARGET_HALF_SIZE + size_change] * 3
    object_scene.set_contact_defaults(geom, collides=False)
    geom.density = 0.0  # display only: no mass, so its size can change freely
    geom.group = 2
    geom.rgba = list(_TARGET_RGBA)
    site = target.add_site()
    site.name = "target_o"
    site.size = [0.005, 0.005, 0.005]
    site.group = 4
    return spec


@functools.lru_cache(maxsize=8)
def compile_die(
    hand: hand_spec.HandOptions = hand_spec.LEGACY, hinge_armature: float = HINGE_ARMATURE
) -> DieScene:
    """Compile the scene once per build (cached; copy ``model`` before editing)."""
    model = hand_spec.compile_spec(build_die_spec(hand, hinge_armature))
    data = mujoco.MjData(model)  # at qpos0, for the bodies' centres of mass
    mujoco.mj_kinematics(model, data)
    body, target = model.body(object_scene.OBJECT_BODY).id, model.body(object_scene.TARGET_BODY).id
    geoms = collision_geoms_of(model, {body})
    return DieScene.of_model(
        model,
        target_geom=model.geom("target_die").id,
        goal_offset=model.body_pos[target] - model.body_pos[body],
        hinge_armature=float(hinge_armature),
        inertia_floor=hand.inertia_floor or 0.0,
        mass_floor=0.001 if hand.inertia_floor is not None else 0.0,
        geom_pos0=model.geom_pos[geoms].copy(),
        geom_size0=model.geom_size[geoms].copy(),
        xipos0=data.xipos.copy(),
        die_bvh=BvhRefit.of_body(model, body),
        target_bvh=BvhRefit.of_body(model, target),
    )


def set_die_physics(
    model: mujoco.MjModel,
    scene: DieScene,
    size_change: float,
    mass: float,
    friction: tuple[float, float, float] | np.ndarray,
) -> None:
    """Give the die of ``model`` a size change, mass and friction, consistently.

    MyoSuite's size change: every box half-size, edge-capsule half length and nonzero edge
    offset grows by ``size_change`` (the capsule radius stays), and so does the goal die. The
    inertia is the specified one scaled with the mass, then floored (:func:`specified_inertia`).
    Besides those fields, what the compiler and ``mj_setConst`` derive is written in closed
    form (see the module docstring); exact for this die on its six joints.
    """
    g = scene.geoms
    pos0, size0 = scene.geom_pos0, scene.geom_size0
    edge = model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
    size = size0.copy()
    size[edge, 1] += size_change
    size[~edge] += size_change
    model.geom_size[g] = size
    model.geom_pos[g] = pos0 + np.sign(pos0) * size_change
    model.geom_rbound[g] = np.where(edge, size[:, 0] + size[:, 1], np.linalg.norm(size, axis=1))
    model.geom_aabb[g, :3] = 0.0
    model.geom_aabb[g[edge], 3:5] = size[edge, :1]
    model.geom_aabb[g[edge], 5] = size[edge, 0] + size[edge, 1]
    model.geom_aabb[g[~edge], 3:] = size[~edge]
    model.geom_friction[g] = friction
    scene.die_bvh.apply(model)
    # The goal die (visual) grows alike.
    tg = scene.target_geom
    model.geom_size[tg] = TARGET_HALF_SIZE + size_change
    model.geom_rbound[tg] = math.sqrt(3.0) * (TARGET_HALF_SIZE + size_change)
    model.geom_aabb[tg, 3:] = TARGET_HALF_SIZE + size_change
    scene.target_bvh.apply(model)

    mass = max(float(mass), scene.mass_floor)
    inertia = max(specified_inertia(mass), scene.inertia_floor)
    # The rotations' length scale: the farthest geom extent from the joint axis point.
    reach = np.linalg.norm(model.geom_pos[g], axis=1) + model.geom_rbound[g]
    set_body_mass(
        model,
        scene.body,
        scene.qvel_adr,
        mass,
        inertia,
        reach.max(),
        scene.xipos0,
        armature=scene.hinge_armature,
    )


def nominal_physics() -> np.ndarray:
    """``[5]``: size change, mass, friction (3) of the nominal die."""
    return np.array([0.0, NOMINAL_MASS, *NOMINAL_FRICTION])
