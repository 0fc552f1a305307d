"""Offscreen rendering of one die env (needs an OpenGL backend, e.g. ``MUJOCO_GL=osmesa``)."""

from __future__ import annotations

from typing import Any

import numpy as np

_RENDERERS: dict[tuple[int, int, int], Any] = {}


def render(env: Any, index: int = 0, width: int = 480, height: int = 360) -> np.ndarray:
    """An RGB frame of env ``index``: the hand, the die and (10 cm to its side) the goal die.

    The goal is the env's mocap body, set at every reset, so nothing needs syncing first.
    """
    import mujoco

    model, data = env.sim.models[index], env.sim.datas[index]
    key = (id(model), width, height)
    renderer = _RENDERERS.get(key)
    if renderer is None:
        renderer = _RENDERERS[key] = mujoco.Renderer(model, height=height, width=width)
    mujoco.mj_kinematics(model, data)
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, camera)
    die = data.xpos[env.scene.body]
    goal = data.xpos[env.scene.target_body]
    camera.lookat[:] = 0.5 * (die + goal)
    camera.distance, camera.elevation, camera.azimuth = 0.4, -35.0, 90.0
    renderer.update_scene(data, camera)
    return renderer.render().copy()
