"""Offscreen rendering of one Baoding env (needs an OpenGL backend, e.g. ``MUJOCO_GL=osmesa``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from curriculum_rl.envs.rendering import RendererCache

_RENDERERS = RendererCache()


def render(env: Any, index: int = 0, width: int = 480, height: int = 360) -> np.ndarray:
    """An RGB frame of env ``index`` with its current targets drawn."""
    import mujoco

    model = env.sync_target_sites(index)
    data = env.sim.datas[index]
    renderer = _RENDERERS.get(model, width, height)
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, camera)
    camera.lookat[:] = data.xpos[env.scene.trapezium]
    camera.distance, camera.elevation, camera.azimuth = 0.35, -50.0, 90.0
    mujoco.mj_kinematics(model, data)
    renderer.update_scene(data, camera)
    return renderer.render().copy()
