"""How far an object is from the hand, and lifting it clear of it.

:func:`contact_geoms` finds an object's and the hand's collision geoms and their gap at a hand
pose, :func:`min_distance` their smallest signed distance in any state, and
:func:`lift_clear_of_hand` raises an object placed by reference-state initialisation (RSI) until
it no longer intersects the hand any more than the default start does.
"""

from __future__ import annotations

import mujoco
import numpy as np

from curriculum_rl_tasks.myohand import hand_spec
from curriculum_rl_tasks.myohand.object_frame import ObjectFrame


def contact_geoms(
    model: mujoco.MjModel, body: int, target: int, hand_qpos: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """``(object geoms, hand geoms, start gap)`` of an object ``body`` beside a goal ``target``.

    The hand geoms are every other collidable geom off the world body; the start gap is the
    object's smallest distance (m; negative = touching) to them with the hand at ``hand_qpos``
    (its 23 joint angles) and the object at zero joint values, resolved up to 5 cm.
    """
    geoms = collision_geoms_of(model, {body})
    hand_geoms = collision_geoms_of(model, set(range(1, model.nbody)) - {body, target})
    data = mujoco.MjData(model)
    data.qpos[: hand_spec.NUM_JOINTS] = hand_qpos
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
