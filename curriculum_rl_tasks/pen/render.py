"""Offscreen rendering of one pen env (needs an OpenGL backend, e.g. ``MUJOCO_GL=osmesa``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from curriculum_rl_tasks.myohand.object_env import render_object_env


def render(env: Any, index: int = 0, width: int = 480, height: int = 360) -> np.ndarray:
    """An RGB frame of env ``index``: the hand with the pen, and the goal pen beside it.

    The goal is the env's mocap body, set at every reset, so nothing needs syncing first.
    """
    return render_object_env(env, index, width, height, distance=0.55, elevation=-30.0)
