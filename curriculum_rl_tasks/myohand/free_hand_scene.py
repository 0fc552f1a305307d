"""The scene of the object-free MyoHand tasks (``hand_pose``, ``hand_reach``).

The hand as built (for both tasks :data:`~curriculum_rl_tasks.hand_spec.hand_spec.COMPOSED`) plus
one world target site per fingertip, ``<tip>_target``, which only rendering reads; compiled once
per build and shared read-only by all envs of a batch (:func:`compile_free_hand`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from curriculum_rl_tasks.myohand import hand_spec

NTIP = len(hand_spec.TIP_SITES)
TARGET_SITE_SUFFIX = "_target"


@dataclass(frozen=True)
class FreeHandScene:
    """A compiled object-free hand model and the indices the envs need.

    Attributes:
        model: the compiled model (shared read-only by all envs of a batch).
        tip_site: ``[5]`` ids of the fingertip sites (:data:`hand_spec.TIP_SITES` order).
        target_site: ``[5]`` ids of the world target sites (rendering only; never read).
        tip0: ``[5, 3]`` fingertip world positions at qpos0 (the open hand, MyoSuite's start).
        jnt_range: ``[23, 2]`` joint ranges.
    """

    model: mujoco.MjModel
    tip_site: np.ndarray
    target_site: np.ndarray
    tip0: np.ndarray
    jnt_range: np.ndarray


# Colours of the five target sites (MyoSuite's `hand_pose` recipe).
_TARGET_RGBA = (
    (0.8, 0.0, 0.0, 0.8), (0.0, 0.8, 0.0, 0.8), (0.0, 0.0, 0.8, 0.8),
    (0.8, 0.8, 0.0, 0.8), (0.8, 0.0, 0.8, 0.8),
)  # fmt: skip


def build_free_hand_spec(hand: hand_spec.HandOptions, timestep: float = 0.002) -> mujoco.MjSpec:
    """The hand plus one world target site per fingertip (``<tip>_target``, for rendering)."""
    spec = hand_spec.build_hand_spec(hand)
    spec.option.timestep = timestep
    for tip, rgba in zip(hand_spec.TIP_SITES, _TARGET_RGBA, strict=True):
        site = spec.worldbody.add_site()
        site.name = tip + TARGET_SITE_SUFFIX
        # Off the world origin: at pos 0 the compiler marks the site "same frame" as the world
        # body and kinematics would ignore later site_pos writes (MyoSuite uses this offset too).
        site.pos = [0.0, 0.0, 0.002]
        site.type = mujoco.mjtGeom.mjGEOM_SPHERE
        site.size = [0.005, 0.005, 0.005]
        site.rgba = list(rgba)
    return spec


@functools.lru_cache(maxsize=8)
def compile_free_hand(hand: hand_spec.HandOptions, timestep: float = 0.002) -> FreeHandScene:
    """Compile :func:`build_free_hand_spec` once per build (cached: envs share it read-only)."""
    model = hand_spec.compile_spec(build_free_hand_spec(hand, timestep))
    if model.nq != hand_spec.NUM_JOINTS or model.nu != hand_spec.NUM_MUSCLES:
        raise RuntimeError(f"expected a 23-joint, 39-muscle hand, got nq={model.nq}, nu={model.nu}")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    tips = np.array([model.site(n).id for n in hand_spec.TIP_SITES])
    return FreeHandScene(
        model=model,
        tip_site=tips,
        target_site=np.array([model.site(n + TARGET_SITE_SUFFIX).id for n in hand_spec.TIP_SITES]),
        tip0=data.site_xpos[tips].copy(),
        jnt_range=model.jnt_range[: hand_spec.NUM_JOINTS].copy(),
    )
