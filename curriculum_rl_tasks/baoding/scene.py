"""The Baoding scene: the MyoHand palm up, two free balls and two targets moving with the hand.

Scene facts (MyoSuite's ``myohand_baoding.xml`` unless stated):

* timestep 0.0025 s (Euler, Newton solver as the hand's defaults);
* balls: spheres, radius 0.022 m, mass 0.043 kg, ``condim=4``, friction (1, 0.005, 1e-4), default
  solref/solimp; their rotational inertia is floored at 1e-4 like every legacy body (the legacy
  compiler's ``boundinertia`` applies to them too) unless the hand is built without a floor;
* ball start positions: the legacy world positions (-.227, -.511, 1.452) and (-.256, -.552,
  1.442), stored here relative to the ``trapezium_r`` frame at the palm-up pose so they follow
  the hand when it is not placed like the legacy one;
* targets: sites on the ``trapezium_r`` body at local ``(x_r cos t - 0.0125, y_r sin t - 0.07,
  -0.02)``. At the start angles 3pi/4 and -pi/4 (P1 radii) they lie 1.3 cm and 1.0 cm from the
  balls' start positions, inside the 1.5 cm success radius, as in MyoSuite (the balls start 3.7
  and 5.5 mm above the hand and settle onto it).

Per-env ball randomisation (:func:`set_ball_physics`) writes the geom size, bounding radius and
AABB, friction, body mass and (floored solid-sphere) inertia, and the qpos0 constants
``mj_setConst`` would recompute (``dof_M0``, ``dof_invweight0``, ``body_invweight0``,
``body_subtreemass``) plus the solver-relevant statistic ``stat.meaninertia`` (and
``stat.meanmass``), in closed form: a few microseconds instead of ~0.4 ms for ``mj_setConst``.
The result equals a model compiled from scratch with those values (tested), except
``stat.meansize``, which only scales visualisation.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from curriculum_rl_tasks.baoding.params import (
    NOMINAL_BALL_FRICTION,
    NOMINAL_BALL_MASS,
    NOMINAL_BALL_RADIUS,
)
from curriculum_rl_tasks.myohand import hand_spec
from curriculum_rl_tasks.myohand.refit import set_body_mass

TIMESTEP = 0.0025
# Target ellipse centre (x, y) and height z in the trapezium frame.
TARGET_CENTER = (-0.0125, -0.07)
TARGET_Z = -0.02
# Legacy ball start positions (world, m) and the same points in the legacy trapezium frame at
# the palm-up pose (pro_sup = -1.57, other joints 0).
LEGACY_BALL_START = ((-0.227, -0.511, 1.452), (-0.256, -0.552, 1.442))
BALL_START_LOCAL = (
    (-0.0191766298, -0.0525986966, -0.0266527116),
    (0.005485599, -0.094558115, -0.010741028),
)
# Clearance (m) between a ball placed by RSI and the nearest hand collider (the legacy start
# positions sit 3.7 and 5.5 mm above the hand).
RSI_CLEARANCE = 0.005

BALL_NAMES = ("ball1", "ball2")
TARGET_SITES = ("target1_site", "target2_site")
_BALL_RGBA = ((1.0, 0.8, 0.31, 1.0), (0.84, 0.59, 0.53, 1.0))
# Geom group of the hand's collision capsules (what the RSI ray looks for).
_HAND_COLLISION_GROUP = 4


@dataclass(frozen=True)
class BaodingScene:
    """A compiled Baoding model and the indices the env needs.

    Attributes:
        model: the compiled model (copy it per env before changing it).
        ball_body, ball_geom, ball_site, target_site: per-ball ids, shape ``[2]``.
        ball_qpos, ball_qvel: first qpos/qvel address of each ball's free joint, shape ``[2]``.
        trapezium: body id of the targets' parent frame.
        ball_start: ``[2, 3]`` default world positions of the ball centres.
        inertia_floor: the principal-inertia floor the balls were compiled with (0 = none).
        mass_floor: the mass floor the balls were compiled with (0 = none).
        xipos0: ``[nbody, 3]`` body centres of mass at qpos0 (for the world's subtree COM).
        hand_geoms: ids of the hand's collidable geoms.
    """

    model: mujoco.MjModel
    ball_body: np.ndarray
    ball_geom: np.ndarray
    ball_site: np.ndarray
    target_site: np.ndarray
    ball_qpos: np.ndarray
    ball_qvel: np.ndarray
    trapezium: int
    ball_start: np.ndarray
    inertia_floor: float
    mass_floor: float
    xipos0: np.ndarray
    hand_geoms: np.ndarray


def sphere_inertia(mass: float, radius: float, floor: float = 0.0) -> float:
    """Principal inertia of a solid sphere, floored like MuJoCo's ``boundinertia``."""
    return max(0.4 * mass * radius * radius, floor)


def build_baoding_spec(hand: hand_spec.HandOptions = hand_spec.LEGACY) -> mujoco.MjSpec:
    """The uncompiled scene: hand (with ``hand`` options), balls, ball and target sites."""
    spec = hand_spec.build_hand_spec(hand)
    spec.option.timestep = TIMESTEP

    # Ball start = legacy points expressed in the trapezium frame at the palm-up pose.
    model = hand_spec.compile_spec(spec)
    data = mujoco.MjData(model)
    data.qpos[: hand_spec.NUM_JOINTS] = hand_spec.palm_up_qpos()
    mujoco.mj_kinematics(model, data)
    trap = model.body("trapezium_r").id
    rot = data.xmat[trap].reshape(3, 3)
    starts = [data.xpos[trap] + rot @ np.asarray(p) for p in BALL_START_LOCAL]

    for name, pos, rgba in zip(BALL_NAMES, starts, _BALL_RGBA, strict=True):
        body = spec.worldbody.add_body()
        body.name = name
        body.pos = pos
        body.add_freejoint()
        geom = body.add_geom()
        geom.name = name
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.size = [NOMINAL_BALL_RADIUS, 0.0, 0.0]
        geom.mass = NOMINAL_BALL_MASS
        geom.condim = 4
        geom.friction = list(NOMINAL_BALL_FRICTION)
        geom.contype = geom.conaffinity = 1
        geom.group = 2
        geom.rgba = list(rgba)
        site = body.add_site()
        site.name = f"{name}_site"
        site.size = [0.005, 0.005, 0.005]
        site.rgba = list(rgba)

    trapezium = spec.body("trapezium_r")
    for name, rgba, angle in zip(
        TARGET_SITES, _BALL_RGBA, (0.75 * math.pi, -0.25 * math.pi), strict=True
    ):
        site = trapezium.add_site()
        site.name = name
        site.type = mujoco.mjtGeom.mjGEOM_SPHERE
        site.size = [0.007, 0.007, 0.007]
        site.rgba = list(rgba)
        site.pos = target_local(angle, 0.025, 0.028)
    return spec


@functools.lru_cache(maxsize=8)
def compile_baoding(hand: hand_spec.HandOptions = hand_spec.LEGACY) -> BaodingScene:
    """Compile the scene once per hand configuration (cached; copy ``model`` before editing)."""
    model = hand_spec.compile_spec(build_baoding_spec(hand))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    body = np.array([model.body(n).id for n in BALL_NAMES])
    jnt = model.body_jntadr[body]
    return BaodingScene(
        model=model,
        ball_body=body,
        ball_geom=np.array([model.geom(n).id for n in BALL_NAMES]),
        ball_site=np.array([model.site(f"{n}_site").id for n in BALL_NAMES]),
        target_site=np.array([model.site(n).id for n in TARGET_SITES]),
        ball_qpos=model.jnt_qposadr[jnt].copy(),
        ball_qvel=model.jnt_dofadr[jnt].copy(),
        trapezium=model.body("trapezium_r").id,
        ball_start=model.body_pos[body].copy(),
        inertia_floor=hand.inertia_floor or 0.0,
        mass_floor=0.001 if hand.inertia_floor is not None else 0.0,
        xipos0=data.xipos.copy(),
        hand_geoms=np.array(
            [
                g
                for g in range(model.ngeom)
                if (model.geom_contype[g] or model.geom_conaffinity[g])
                and model.geom_bodyid[g] not in (0, *body)
            ]
        ),
    )


def target_local(theta: np.ndarray | float, x_radius, y_radius) -> np.ndarray:  # noqa: ANN001
    """Target position(s) in the trapezium frame: ``[..., 3]`` for angle(s) ``theta``."""
    theta = np.asarray(theta, dtype=np.float64)
    out = np.empty((*theta.shape, 3))
    out[..., 0] = np.asarray(x_radius) * np.cos(theta) + TARGET_CENTER[0]
    out[..., 1] = np.asarray(y_radius) * np.sin(theta) + TARGET_CENTER[1]
    out[..., 2] = TARGET_Z
    return out


def set_ball_physics(
    model: mujoco.MjModel,
    scene: BaodingScene,
    ball: int,
    radius: float,
    mass: float,
    friction: tuple[float, float, float] | np.ndarray,
    derived: bool = True,
) -> None:
    """Give ball ``ball`` (0 or 1) of ``model`` a new radius, mass and friction.

    ``derived=False`` writes only ``geom_size``, ``body_mass`` and ``geom_friction``, as the 2022
    code that trained and scored the MyoChallenge winner did (it skipped ``mj_setConst``, so the
    inertia and every derived constant keep the nominal ball's values). ``derived=True`` (as
    MyoSuite 3.0, which recompiles the balls) also writes what ``mj_setConst`` and the compiler
    derive from them, in closed form, exact for a centred sphere on a free joint: the geom's
    bounding sphere, AABB and BVH node (half-size r), the dofs' diagonal inertia ``dof_M0`` (m,
    m, m, I, I, I), ``dof_invweight0``/``body_invweight0`` (1/m, 1/I), ``dof_length`` (r for the
    rotations), the ball's and the world's subtree mass, the world-COM offsets of COM-tracking
    cameras and lights on the world body, and the statistics ``meaninertia`` (it scales the
    solver's convergence test) and ``meanmass``.
    """
    g, b = int(scene.ball_geom[ball]), int(scene.ball_body[ball])
    model.geom_size[g, 0] = radius
    if not derived:
        model.geom_friction[g] = friction
        model.body_mass[b] = mass
        return
    model.geom_rbound[g] = radius
    model.geom_aabb[g, 3:] = radius
    model.bvh_aabb[model.body_bvhadr[b], 3:] = radius
    model.geom_friction[g] = friction
    mass = max(float(mass), scene.mass_floor)
    inertia = sphere_inertia(mass, radius, scene.inertia_floor)
    set_body_mass(model, b, int(model.body_dofadr[b]), mass, inertia, radius, scene.xipos0)


def place_above_hand(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    scene: BaodingScene,
    ball: int,
    xy: np.ndarray,
    top: float,
    clearance: float = RSI_CLEARANCE,
) -> None:
    """Put ball ``ball`` at ``xy``, ``clearance`` (to 0.01 mm above) from the nearest hand collider.

    A ray cast down from height ``top`` gives the first guess (the surface under the centre);
    the ball is then lifted until its closest distance to every hand collider is ``clearance``,
    since a neighbouring finger or the thumb can be closer than the surface right below. The
    distance changes by at most as much as the height, so stepping up by the missing clearance
    never passes the first height that has it, and reaches it in one or two steps where the
    nearest surface is below the ball; a bisection takes over where that is slow. ``data`` must
    hold the current kinematics; afterwards only the ball's qpos and geom position are new (run
    ``mj_kinematics`` or ``mj_step1`` before reading anything else).
    """
    adr = int(scene.ball_qpos[ball])
    geom = int(scene.ball_geom[ball])
    radius = float(model.geom_size[geom, 0])
    groups = np.zeros(6, dtype=np.uint8)
    groups[_HAND_COLLISION_GROUP] = 1
    hit = np.array([-1], dtype=np.int32)
    start = np.array([xy[0], xy[1], top])
    dist = mujoco.mj_ray(model, data, start, np.array([0.0, 0.0, -1.0]), groups, 1, -1, hit)
    surface = top - dist if hit[0] >= 0 else top - 0.1

    # Only colliders whose bounding sphere can come within the distance cap (2 x clearance) of
    # the ball on its vertical line matter; the others would report the cap. Same result, a
    # fraction of the distance queries.
    hand = np.asarray(scene.hand_geoms)
    reach = np.linalg.norm(data.geom_xpos[hand, :2] - np.asarray(xy[:2]), axis=1)
    rbound = model.geom_rbound[hand]
    near = hand[(rbound == 0) | (reach - rbound - radius < 2.0 * clearance)].tolist()
    cap = 2.0 * clearance
    # Moving the ball moves only its geom (the distances read geom_xpos): no kinematics pass.
    offset = data.geom_xpos[geom] - data.xpos[model.geom_bodyid[geom]]
    geom_xpos = data.geom_xpos[geom]

    def gap_at(z: float) -> float:
        data.qpos[adr : adr + 3] = (xy[0], xy[1], z)
        geom_xpos[:] = data.qpos[adr : adr + 3] + offset
        return min(
            (mujoco.mj_geomDistance(model, data, geom, h, cap, None) for h in near), default=cap
        )

    lo = surface + radius + clearance
    gap = gap_at(lo)
    for _ in range(20):
        if gap >= clearance:
            return
        lo += clearance + 1e-5 - gap
        gap = gap_at(lo)
    # Slow progress (the nearest collider beside the ball): bracket, then bisect.
    hi = lo + (clearance - gap)
    while gap_at(hi) < clearance:
        lo, hi = hi, hi + 2.0 * (hi - lo)
    while hi - lo > 1e-5:
        mid = 0.5 * (lo + hi)
        if gap_at(mid) < clearance:
            lo = mid
        else:
            hi = mid
    gap_at(hi)
