"""Offscreen rendering of one hand-pose env (needs OpenGL, e.g. ``MUJOCO_GL=osmesa``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from curriculum_rl_tasks.myohand.free_hand_env import render_env


def render(env: Any, index: int = 0, width: int = 480, height: int = 360) -> np.ndarray:
    """An RGB frame of env ``index``; the target sites mark the fingertips of the target pose."""
    return render_env(env, index, width, height)
