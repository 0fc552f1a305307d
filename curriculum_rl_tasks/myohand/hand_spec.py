"""The MyoHand of myo-sim, built as an editable ``MjSpec`` for all hand tasks.

``myo_sim.load_spec("myohand_r")`` gives the right hand pruned from the myo-sim arm (23 joints,
39 muscles) on a static torso scaffold. MyoSuite's Baoding/die challenge envs instead use the
*legacy* hand (``myosuite/envs/myo/assets/hand/assets/myohand_{assets,body}.xml``). Compiled side
by side (mujoco 3.17, myosuite 3.0.0's XML), the two differ in these ways, each of which
:class:`HandOptions` can undo:

* ``inertia_floor``: the legacy compiler floors every body's principal inertia at 1e-4 and mass
  at 1 g (``boundinertia``/``boundmass``), which conditions the mass matrix of the tiny bones.
  Bodies added to the spec later (task objects) are floored too, as in the legacy XML.
* ``collision``: legacy = every hand "skin" capsule collides (fingers, thumb, palm, two radius
  and one ulna capsule), with hand self-collision (``contype = conaffinity = 1``). myo-sim has the
  same capsules (identical sizes and poses) but ``conaffinity=0``, plus an extra radius capsule,
  a humerus capsule and torso/head colliders. ``"palm"`` keeps only the five palm/metacarpal
  skins (myo-sim's "coarse" mode, myo-sim issue #127). ``"none"`` switches every collider off
  (the object-free pose/reach tasks: MyoSuite's composed hand has no contacts either).
* ``skin_solimp``: legacy hand geoms use ``solimp = 0.8 0.8 0.01 0.5 2`` (myo-sim 0.9 0.95 0.001
  except on the palm skins).
* ``lunate_phantom_mass``: pruning dropped two unused wrap cylinders from the lunate, whose
  ~14.2 g (density 1000) legacy MuJoCo counts into the lunate's mass and inertia.
* ``legacy_placement``: the legacy forearm hangs ~8 cm lower and ~6 deg differently rotated,
  which changes the palm's tilt against gravity and the absolute heights that tasks threshold on.
* ``legacy_radius_inertia``: myo-sim floors the radius's principal inertia at 1e-3 (legacy:
  4.4e-4, 4.2e-4, 1e-4), which changes the pronators' ``acc0`` and so their peak force by ~10%.
* ``legacy_kinematics``: myo-sim swapped the ranges of the two thumb-CMC joints (the axes are in
  the same order) and changed the little finger's DIP axis.

MyoSuite's pose and reach envs use yet another build, the *composed* myo-sim hand of its
``hand_pose`` recipe (``build_right_hand_from_arm_spec()`` with its root moved onto the legacy
world frame): myo-sim physics, legacy placement, no colliders that can touch. :data:`COMPOSED`
is that build (fingertips within 2.1e-5 m of it at qpos0; checked against myo-sim 0.2.4).

Remaining known differences (not undone): two extensor torus-wrap positions (EDC3/EDC5 moment
arms, < 5 mm) and the static scaffold bodies. Joint order, names (``*_r``) and axes otherwise
match, so observation indices carry over.
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

# Hand joints in qpos order (the legacy order; only the names differ: legacy has no "_r" and
# names the first/second thumb-CMC axes "cmc_abduction"/"cmc_flexion").
JOINT_NAMES: tuple[str, ...] = (
    "pro_sup_r", "deviation_r", "flexion_r",
    "cmc_flexion_r", "cmc_abduction_r", "mp_flexion_r", "ip_flexion_r",
    "mcp2_flexion_r", "mcp2_abduction_r", "pm2_flexion_r", "md2_flexion_r",
    "mcp3_flexion_r", "mcp3_abduction_r", "pm3_flexion_r", "md3_flexion_r",
    "mcp4_flexion_r", "mcp4_abduction_r", "pm4_flexion_r", "md4_flexion_r",
    "mcp5_flexion_r", "mcp5_abduction_r", "pm5_flexion_r", "md5_flexion_r",
)  # fmt: skip

# Muscle actuators in ctrl order (same order as MyoSuite's legacy hand).
ACTUATOR_NAMES: tuple[str, ...] = (
    "ECRL_r", "ECRB_r", "ECU_r", "FCR_r", "FCU_r", "PL_r", "PT_r", "PQ_r",
    "FDS5_r", "FDS4_r", "FDS3_r", "FDS2_r", "FDP5_r", "FDP4_r", "FDP3_r", "FDP2_r",
    "EDC5_r", "EDC4_r", "EDC3_r", "EDC2_r", "EDM_r", "EIP_r", "EPL_r", "EPB_r",
    "FPL_r", "APL_r", "OP_r",
    "RI2_r", "LU_RB2_r", "UI_UB2_r", "RI3_r", "LU_RB3_r", "UI_UB3_r",
    "RI4_r", "LU_RB4_r", "UI_UB4_r", "RI5_r", "LU_RB5_r", "UI_UB5_r",
)  # fmt: skip

NUM_JOINTS = len(JOINT_NAMES)
NUM_MUSCLES = len(ACTUATOR_NAMES)

# Pronation-supination angle that turns the palm up (the joint range is +-1.5708; MyoSuite uses
# -1.57 for Baoding).
PALM_UP_PRO_SUP = -1.57

# The legacy solimp of all hand geoms (MyoSuite's ``myohand`` default class).
LEGACY_SKIN_SOLIMP = (0.8, 0.8, 0.01, 0.5, 2.0)

# World pose of the ulna (the fixed parent of the first hand joint) in the legacy model: the
# product of the legacy chain thorax (0, .08, 1.4) euler (1.57, -1.57, 0) -> clavicle -> ...
# -> humphant1 euler (0, 0, 1.57) -> ulna (all joint-free), evaluated with MuJoCo.
LEGACY_ULNA_POS = (-0.1574826724, -0.192976074, 1.3990861226)
LEGACY_ULNA_QUAT = (7.0710694934e-01, 2.8154394165e-04, -7.0710650094e-01, 2.8154394165e-04)

# Legacy radius inertia (body frame) and its centre of mass.
LEGACY_RADIUS_FULLINERTIA = (0.00043855, 8.859e-05, 0.00040258, 3.014e-05, -4.24e-06, 6.418e-05)
LEGACY_RADIUS_IPOS = (0.0336341, -0.181559, 0.0156)

# The two legacy lunate wrap cylinders myo-sim prunes (name, radius, half-length, pos); both
# share the legacy quat below. Their mass and inertia are what "phantom mass" restores.
_LUNATE_PHANTOMS = (
    ("WristExtensor_phantom", 0.008, 0.02, (0.0007, 0.0, 0.003)),
    ("WristFlexor_phantom", 0.007, 0.02, (0.0, -0.01, -0.004)),
)
_LUNATE_PHANTOM_QUAT = (0.807649, -0.0333177, 0.588355, 0.0207694)

# The palm/metacarpal skins (kept by collision="palm").
PALM_SKIN_GEOMS = ("1mcskin_r", "2mcskin_coll_r", "3mcskin_coll_r", "4mcski_r", "5mcskin_r")
# myo-sim colliders that have no legacy counterpart (dropped by collision="legacy").
_NON_LEGACY_HAND_GEOMS = ("radius_coll_r",)
# Root of the hand's collidable subtree (ulna and everything below it).
_HAND_ROOT_BODY = "ulna_r"

CollisionMode = Literal["legacy", "myosim", "palm", "none"]
COLLISION_MODES: tuple[str, ...] = ("legacy", "myosim", "palm", "none")

# The five fingertip sites (thumb, index, middle, ring, little), in MyoSuite's reach order.
TIP_SITES: tuple[str, ...] = ("THtip_r", "IFtip_r", "MFtip_r", "RFtip_r", "LFtip_r")

_ATTACH_WARNING = "Attaching a spec with an empty prefix"


@dataclass(frozen=True)
class HandOptions:
    """How to build the MyoHand (see the module docstring for what each option undoes)."""

    # Principal-inertia floor (kg m^2) for every body, with a 1 g mass floor; None = myo-sim's.
    inertia_floor: float | None = 1e-4
    # "legacy" (MyoSuite skin set + self-collision), "myosim" (as built), "palm" (palm skins only),
    # "none" (no colliders at all).
    collision: str = "legacy"
    # solimp of every collidable hand geom; None keeps myo-sim's values.
    skin_solimp: tuple[float, float, float, float, float] | None = LEGACY_SKIN_SOLIMP
    # Restore the legacy lunate mass (two pruned wrap cylinders, ~14.2 g).
    lunate_phantom_mass: bool = True
    # Move the arm rigidly so the forearm sits where MyoSuite's legacy hand is.
    legacy_placement: bool = True
    # Use the legacy radius inertia instead of myo-sim's 1e-3 floor.
    legacy_radius_inertia: bool = True
    # Legacy thumb-CMC joint ranges and little-finger DIP axis.
    legacy_kinematics: bool = True
    # Delete sites no tendon, actuator or sensor uses (myo-sim keeps ~850 from the pruned arm
    # muscles; they cost kinematics time every substep). Names in ``keep_sites`` survive.
    prune_sites: bool = True
    # Sites to keep when pruning (exact names); fingertip sites ("*tip*") are always kept.
    keep_sites: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("skin_solimp", "keep_sites"):  # lists from YAML / OmegaConf
            if isinstance(getattr(self, name), list):
                object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.collision not in COLLISION_MODES:
            raise ValueError(f"collision must be one of {COLLISION_MODES}, got {self.collision!r}")


# MyoSuite's legacy hand physics (the default) and myo-sim's hand unchanged.
LEGACY = HandOptions()
MYOSIM = HandOptions(
    inertia_floor=None,
    collision="myosim",
    skin_solimp=None,
    lunate_phantom_mass=False,
    legacy_placement=False,
    legacy_radius_inertia=False,
    legacy_kinematics=False,
    prune_sites=False,
)
# MyoSuite's pose/reach hand (recipe ``hand_pose``): myo-sim's composed hand placed in the legacy
# world frame, nothing that can collide; unused sites pruned (same dynamics, faster kinematics).
COMPOSED = HandOptions(
    inertia_floor=None,
    collision="none",
    skin_solimp=None,
    lunate_phantom_mass=False,
    legacy_placement=True,
    legacy_radius_inertia=False,
    legacy_kinematics=False,
    prune_sites=True,
)


@contextlib.contextmanager
def _quiet_attach_warning() -> Iterator[None]:
    """Drop MuJoCo's empty-prefix attach warning (C and Python side) inside the block.

    myo-sim attaches its fragments with an empty prefix; MuJoCo then warns on every load and
    compile, and the C side appends to ``MUJOCO_LOG.TXT`` in the working directory. Any other
    MuJoCo warning raised meanwhile is re-raised as a Python ``RuntimeWarning``.
    """
    previous = mujoco.get_mju_user_warning()

    def on_warning(message: str) -> None:
        if _ATTACH_WARNING not in message:
            warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)

    mujoco.set_mju_user_warning(on_warning)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=_ATTACH_WARNING)
            yield
    finally:
        mujoco.set_mju_user_warning(previous)


def load_hand_spec(inertia_floor: float | None = 1e-4) -> mujoco.MjSpec:
    """myo-sim's right hand as an editable spec (``inertia_floor`` as in ``myo_sim.load_spec``)."""
    import myo_sim

    with _quiet_attach_warning():
        return myo_sim.load_spec("myohand_r", inertia_floor=inertia_floor)


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile a spec built on :func:`load_hand_spec` without the attach-warning noise."""
    with _quiet_attach_warning():
        return spec.compile()


def build_hand_spec(options: HandOptions = LEGACY) -> mujoco.MjSpec:
    """Build the MyoHand spec with ``options`` applied (uncompiled; add task objects to it)."""
    spec = load_hand_spec(options.inertia_floor)
    set_collision_mode(spec, options.collision)
    if options.skin_solimp is not None:
        set_hand_solimp(spec, options.skin_solimp)
    if options.lunate_phantom_mass:
        add_lunate_phantom_mass(spec)
    if options.legacy_radius_inertia:
        set_legacy_radius_inertia(spec)
    if options.legacy_kinematics:
        set_legacy_kinematics(spec)
    if options.prune_sites:
        prune_unused_sites(spec, options.keep_sites)
    if options.legacy_placement:
        place_like_legacy(spec)
    return spec


def palm_up_qpos() -> np.ndarray:
    """The 23 hand joint angles of the palm-up start pose (all 0 but pronation-supination)."""
    q = np.zeros(NUM_JOINTS)
    q[0] = PALM_UP_PRO_SUP
    return q


def hand_subtree_bodies(spec: mujoco.MjSpec, root: str = _HAND_ROOT_BODY) -> list[mujoco.MjsBody]:
    """The bodies of the hand from ``root`` (default the ulna) down."""
    out, stack = [], [spec.body(root)]
    while stack:
        body = stack.pop()
        out.append(body)
        stack.extend(body.bodies)
    return out


def hand_collision_geoms(spec: mujoco.MjSpec) -> list[mujoco.MjsGeom]:
    """The collidable geoms of the hand subtree (any nonzero contype/conaffinity)."""
    return [g for b in hand_subtree_bodies(spec) for g in b.geoms if g.contype or g.conaffinity]


def set_collision_mode(spec: mujoco.MjSpec, mode: CollisionMode) -> None:
    """Choose which hand geoms collide (see :class:`HandOptions`); edits ``spec`` in place."""
    if mode == "myosim":
        return
    if mode == "none":
        for g in spec.geoms:
            g.contype = g.conaffinity = 0
        for pair in list(spec.pairs):
            spec.delete(pair)
        return
    hand = hand_collision_geoms(spec)
    hand_ids = {id(g) for g in hand}
    # Scaffold colliders (torso, head, humerus) and their explicit pairs go in both modes.
    for g in spec.geoms:
        if (g.contype or g.conaffinity) and id(g) not in hand_ids and g.parent.name != "world":
            g.contype = g.conaffinity = 0
    for pair in list(spec.pairs):
        spec.delete(pair)
    if mode == "legacy":
        for g in hand:
            if g.name in _NON_LEGACY_HAND_GEOMS:
                g.contype = g.conaffinity = 0
            else:
                g.contype = g.conaffinity = 1
    elif mode == "palm":
        for g in hand:
            on = g.name in PALM_SKIN_GEOMS
            g.contype, g.conaffinity = (1, 0) if on else (0, 0)
    else:
        raise ValueError(f"unknown collision mode {mode!r}; use one of {COLLISION_MODES}")


def set_hand_solimp(spec: mujoco.MjSpec, solimp: tuple[float, ...]) -> None:
    """Set ``solimp`` on every collidable hand geom."""
    for g in hand_collision_geoms(spec):
        g.solimp = list(solimp)


def add_lunate_phantom_mass(spec: mujoco.MjSpec) -> None:
    """Add the two legacy lunate wrap cylinders back as invisible, non-colliding mass."""
    lunate = spec.body("lunate_r")
    for name, radius, half_length, pos in _LUNATE_PHANTOMS:
        g = lunate.add_geom()
        g.name = name
        g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        g.size = [radius, half_length, 0.0]
        g.pos = list(pos)
        g.quat = list(_LUNATE_PHANTOM_QUAT)
        g.contype = g.conaffinity = 0
        g.group = 3


def set_legacy_radius_inertia(spec: mujoco.MjSpec) -> None:
    """Replace the radius's floored inertia with the legacy full inertia tensor."""
    radius = spec.body("radius_r")
    radius.inertia = [0.0, 0.0, 0.0]
    radius.iquat = [1.0, 0.0, 0.0, 0.0]
    radius.fullinertia = list(LEGACY_RADIUS_FULLINERTIA)
    radius.ipos = list(LEGACY_RADIUS_IPOS)
    radius.explicitinertial = True


def set_legacy_kinematics(spec: mujoco.MjSpec) -> None:
    """Legacy thumb-CMC ranges (swapped in myo-sim) and little-finger DIP axis."""
    spec.joint("cmc_flexion_r").range = [-0.5, 0.78]
    spec.joint("cmc_abduction_r").range = [-0.78, 0.7]
    spec.joint("md5_flexion_r").axis = [0.643112, -0.226804, 0.731414]


def prune_unused_sites(spec: mujoco.MjSpec, keep: tuple[str, ...] = ()) -> int:
    """Delete sites no tendon path, actuator or sensor refers to; return how many went.

    Site names containing ``"tip"`` (fingertips, used by reach tasks) and names in ``keep``
    are kept.
    """
    used = set(keep)
    for tendon in spec.tendons:
        for k in range(len(tendon.path)):
            wrap = tendon.path[k]
            if wrap.target is not None and isinstance(wrap.target, mujoco.MjsSite):
                used.add(wrap.target.name)
            if wrap.sidesite is not None:
                used.add(wrap.sidesite.name)
    for actuator in spec.actuators:
        if actuator.trntype == mujoco.mjtTrn.mjTRN_SITE:
            used.update((actuator.target, actuator.refsite))
    for sensor in spec.sensors:
        used.update((sensor.objname, sensor.refname))
    removed = 0
    for site in list(spec.sites):
        if site.name not in used and "tip" not in site.name:
            spec.delete(site)
            removed += 1
    return removed


def place_like_legacy(spec: mujoco.MjSpec) -> None:
    """Move the whole arm rigidly so the ulna lands on its legacy world pose.

    The arm is moved at its first frame-free body (the clavicle), so muscle paths, which run
    from the humerus down, keep their lengths.
    """
    model = compile_spec(spec)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    ulna = model.body("ulna_r").id
    # T maps the current ulna pose onto the legacy one: T = legacy * current^-1.
    q_inv = np.zeros(4)
    mujoco.mju_negQuat(q_inv, data.xquat[ulna])
    q_t = np.zeros(4)
    mujoco.mju_mulQuat(q_t, np.asarray(LEGACY_ULNA_QUAT), q_inv)
    r_t = np.zeros(9)
    mujoco.mju_quat2Mat(r_t, q_t)
    r_t = r_t.reshape(3, 3)
    p_t = np.asarray(LEGACY_ULNA_POS) - r_t @ data.xpos[ulna]

    body = spec.body("clavicle_r")
    b = model.body("clavicle_r").id
    parent = model.body_parentid[b]
    new_pos = r_t @ data.xpos[b] + p_t
    new_quat = np.zeros(4)
    mujoco.mju_mulQuat(new_quat, q_t, data.xquat[b])
    parent_inv = np.zeros(4)
    mujoco.mju_negQuat(parent_inv, data.xquat[parent])
    local_quat = np.zeros(4)
    mujoco.mju_mulQuat(local_quat, parent_inv, new_quat)
    body.pos = data.xmat[parent].reshape(3, 3).T @ (new_pos - data.xpos[parent])
    body.quat = local_quat


@functools.lru_cache(maxsize=1)
def _legacy_hand_model() -> mujoco.MjModel:
    return compile_spec(build_hand_spec(LEGACY))


def legacy_world_transform(
    model: mujoco.MjModel, qpos: np.ndarray, body: str = "trapezium_r"
) -> tuple[np.ndarray, np.ndarray]:
    """``(R, p)``: ``x -> R x + p`` carries a legacy-world point to that spot on ``model``'s hand.

    Task objects are specified in MyoSuite's legacy world coordinates. For a hand built without
    ``legacy_placement`` they should still sit in the same place relative to the hand: this is
    the rigid map taking a point fixed to ``body`` of the legacy-placed hand at hand pose
    ``qpos`` (the 23 hand joints) to that point of ``body`` of ``model`` at the same pose
    (identity, up to rounding, when ``model`` is placed like the legacy hand).
    """
    poses = []
    for m in (_legacy_hand_model(), model):
        d = mujoco.MjData(m)
        d.qpos[:NUM_JOINTS] = qpos
        mujoco.mj_kinematics(m, d)
        b = m.body(body).id
        poses.append((d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy()))
    (r_legacy, p_legacy), (r_model, p_model) = poses
    rot = r_model @ r_legacy.T
    return rot, p_model - rot @ p_legacy
