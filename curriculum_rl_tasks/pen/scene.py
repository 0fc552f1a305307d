"""The pen scene: the MyoHand palm up, a pen on six joints lying across the palm, a goal pen.

Scene facts (MyoSuite 3.0.0's ``hand_pen`` recipe on its legacy hand seed unless stated):

* timestep 0.002 s (the legacy hand assets' option; Euler, Newton solver as the hand's defaults);
* the pen body ``Object`` at the legacy world position (-0.230, -0.530, 1.445), turned by the
  Euler angles (0, 1.27, 0) (its axis (0.955, 0, 0.296): across the palm, tilted up 17 deg);
* its geoms: the colliding barrel, a cylinder of radius 0.015 m and half length 0.065 m, condim
  4, density 1500 (MuJoCo's default friction/solref/solimp); three visual, non-colliding parts
  with MuJoCo's default density 1000 that still count into the mass -- the cap (cylinder r 0.017,
  half length 0.020 at z -0.0455), the end (r 0.013, 0.002 at z 0.067) and the clip (box
  (0.004, 0.006, 0.03) at (-0.015, 0, -0.0255)): 0.182 kg in all, its centre of mass 9 mm from
  the body origin towards the cap;
* sites ``object_top``/``object_bottom`` at z = +-0.065: the pen's axis points bottom -> top;
* joints ``OBJTx/y/z`` (slides) and ``OBJRx/y/z`` (hinges) along the pen body's axes, all
  unlimited and undamped; the hinges get a small armature (1e-6 by default, MyoSuite: 0)
  against the Euler angles' gimbal lock;
* ``eps_ball``: the start position and the 7.5 cm drop radius around it (a display sphere);
* the goal pen ``target`` at (0, -0.54, 1.382), away from the hand: a copy of the pen that never
  collides. MyoSuite turns a static body; here it is a mocap body, so each env's goal lives in its
  own ``MjData`` (``mocap_quat``) and never needs a model write.

With a hand not placed like the legacy one (``hand_legacy_placement=False``) the pen, eps ball and
goal are moved with the hand (translated along with the ``trapezium_r`` bone at the start pose),
keeping their world orientation. The pen task randomises no physics, so all envs share one model.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from curriculum_rl_tasks.myohand import hand_spec, object_scene, rotations
from curriculum_rl_tasks.myohand.object_scene import ObjectScene

TIMESTEP = 0.002
LEGACY_PEN_POS = (-0.230, -0.530, 1.445)
PEN_EULER = (0.0, 1.27, 0.0)
LEGACY_TARGET_POS = (0.0, -0.54, 1.382)
BARREL_RADIUS = 0.015
BARREL_HALF_LENGTH = 0.065
BARREL_DENSITY = 1500.0
# Visual parts (name, type, size, position), MuJoCo's default density 1000.
_PARTS = (
    ("cap", mujoco.mjtGeom.mjGEOM_CYLINDER, (0.017, 0.020, 0.0), (0.0, 0.0, -0.0455)),
    ("end", mujoco.mjtGeom.mjGEOM_CYLINDER, (0.013, 0.002, 0.0), (0.0, 0.0, 0.067)),
    ("clip", mujoco.mjtGeom.mjGEOM_BOX, (0.004, 0.006, 0.03), (-0.015, 0.0, -0.0255)),
)
# Drop radius (m) shown by the eps_ball site.
EPS_BALL_RADIUS = 0.075
# Default armature of the pen's hinges (MyoSuite: 0; see PenEnvConfig).
HINGE_ARMATURE = 1e-6


def _add_pen_geoms(body: mujoco.MjsBody, prefix: str, colliding: bool, rgba: tuple) -> None:
    barrel = body.add_geom()
    barrel.name = prefix or "pen"
    barrel.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    barrel.size = [BARREL_RADIUS, BARREL_HALF_LENGTH, 0.0]
    object_scene.set_contact_defaults(barrel, collides=colliding, condim=4)
    barrel.density = BARREL_DENSITY if colliding else 0.0
    barrel.rgba = list(rgba)
    barrel.group = 2
    for name, kind, size, pos in _PARTS:
        geom = body.add_geom()
        geom.name = f"{prefix}{name}"
        geom.type = kind
        geom.size = list(size)
        geom.pos = list(pos)
        object_scene.set_contact_defaults(geom, collides=False)
        geom.density = 1000.0 if colliding else 0.0
        geom.rgba = [0.0, 0.5, 1.0, 1.0] if colliding else [0.0, 1.0, 0.5, 1.0]
        geom.group = 2
    for name, z, site_rgba in (
        ("top", 1.0, (0.8, 0.2, 0.2, 1.0)),
        ("bottom", -1.0, (0.2, 0.8, 0.2, 1.0)),
    ):
        site = body.add_site()
        site.name = f"{'object' if colliding else 'target'}_{name}"
        site.type = mujoco.mjtGeom.mjGEOM_SPHERE
        site.size = [0.005, 0.005, 0.005]
        site.pos = [0.0, 0.0, z * BARREL_HALF_LENGTH]
        site.rgba = list(site_rgba)


def build_pen_spec(
    hand: hand_spec.HandOptions = hand_spec.LEGACY, hinge_armature: float = HINGE_ARMATURE
) -> mujoco.MjSpec:
    """The uncompiled scene: hand, pen, eps ball and goal pen.

    ``hinge_armature`` is the armature of the pen's hinges (see ``PenEnvConfig``).
    """
    spec, pen_pos, target_pos = object_scene.object_task_spec(
        hand, TIMESTEP, LEGACY_PEN_POS, LEGACY_TARGET_POS
    )

    eps = spec.worldbody.add_site()
    eps.name = "eps_ball"
    eps.type = mujoco.mjtGeom.mjGEOM_SPHERE
    eps.pos = pen_pos
    eps.size = [EPS_BALL_RADIUS] * 3
    eps.rgba = [1.0, 1.0, 0.0, 0.1]
    eps.group = 1

    pen = object_scene.add_object_body(spec, pen_pos)
    pen.quat = rotations.mat_to_quat(rotations.euler_to_mat(np.array(PEN_EULER)))
    object_scene.add_object_joints(
        pen, slide_range=None, damping=0.0, hinge_armature=hinge_armature
    )
    _add_pen_geoms(pen, "", colliding=True, rgba=(0.6, 0.6, 0.6, 0.6))

    target = object_scene.add_goal_body(spec, target_pos)
    _add_pen_geoms(target, "target_", colliding=False, rgba=(0.6, 0.6, 0.6, 0.3))
    return spec


@functools.lru_cache(maxsize=8)
def compile_pen(
    hand: hand_spec.HandOptions = hand_spec.LEGACY, hinge_armature: float = HINGE_ARMATURE
) -> ObjectScene:
    """Compile the scene once per build (cached; copy ``model`` before editing)."""
    return ObjectScene.of_model(hand_spec.compile_spec(build_pen_spec(hand, hinge_armature)))
