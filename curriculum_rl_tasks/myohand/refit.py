"""Refitting what the compiler and ``mj_setConst`` derive after a per-env edit of a compiled
model: a body's collision BVH after its geoms were resized (:class:`BvhRefit`), and the masses,
inertias and statistics after a body's mass changed (:func:`set_body_mass`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from curriculum_rl_tasks.myohand.rotations import quat_to_mat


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


def set_body_mass(
    model: mujoco.MjModel,
    body: int,
    dof: int,
    mass: float,
    inertia: float,
    rotation_length: float,
    xipos0: np.ndarray,
    armature: float = 0.0,
) -> None:
    """Give ``body`` the mass ``mass`` and principal inertia ``inertia`` (all three axes), and
    write what the compiler and ``mj_setConst`` derive from them, in closed form.

    Exact for a body centred on six dofs from ``dof`` on -- three translations, then three
    rotations through its centre of mass (a free joint, or the object joints) -- whose
    rotations have the armature ``armature``: its and the world's subtree mass,
    ``body_invweight0``, the dofs' diagonal inertia ``dof_M0`` and ``dof_invweight0``, the
    rotations' ``dof_length`` (``rotation_length``), ``stat.meaninertia`` (it scales the
    solver's convergence test) and ``stat.meanmass``, and the world-COM offsets of the
    COM-tracking cameras and lights on the world body (``xipos0``: every body's centre of mass
    at qpos0).
    """
    model.body_subtreemass[0] += mass - model.body_mass[body]
    model.body_subtreemass[body] = mass
    model.body_mass[body] = mass
    model.body_inertia[body] = inertia
    rot_inertia = inertia + armature  # the rotations' diagonal of M at qpos0
    model.body_invweight0[body] = (1.0 / mass, 1.0 / rot_inertia)
    model.dof_M0[dof : dof + 3] = mass
    model.dof_M0[dof + 3 : dof + 6] = rot_inertia
    model.dof_invweight0[dof : dof + 3] = 1.0 / mass
    model.dof_invweight0[dof + 3 : dof + 6] = 1.0 / rot_inertia
    model.dof_length[dof + 3 : dof + 6] = rotation_length
    model.stat.meaninertia = float(model.dof_M0.sum() / model.nv)
    model.stat.meanmass = float(model.body_mass[1:].mean())
    com0 = model.body_mass @ xipos0 / model.body_mass.sum()
    on_world = model.cam_bodyid == 0
    model.cam_poscom0[on_world] = model.cam_pos0[on_world] - com0
    on_world = model.light_bodyid == 0
    model.light_poscom0[on_world] = model.light_pos0[on_world] - com0
