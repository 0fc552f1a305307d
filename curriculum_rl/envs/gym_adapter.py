"""A gymnasium view of a single-env :class:`BatchedEnv`, for ``gymnasium.make`` and other libraries.

The task's ``info`` stays lean: per-episode statistics appear only on the step that ends the
episode (under ``info["episode"]``), never per-step observation dicts.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from curriculum_rl.envs.batched import BatchedEnv


class GymTaskEnv(gym.Env):
    """One environment of a task as a ``gymnasium.Env``.

    Args:
        make_batched: ``make_batched(num_envs) -> BatchedEnv`` (called with ``num_envs=1``).
        render_fn: optional ``render_fn(batched_env) -> RGB array`` for ``render_mode="rgb_array"``.
        render_mode: gymnasium render mode (``None`` or ``"rgb_array"``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 40}

    def __init__(
        self,
        make_batched: Callable[[int], BatchedEnv],
        render_fn: Callable[[BatchedEnv], np.ndarray] | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.batched = make_batched(1)
        self._render_fn = render_fn
        self.render_mode = render_mode
        n_obs, n_act = self.batched.observation_size, self.batched.action_size
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n_act,), np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self.batched.seed(seed)
        if options and "params" in options:
            self.batched.set_params(options["params"])
        return self.batched.reset()[0], {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        result = self.batched.step(np.asarray(action, dtype=np.float32).reshape(1, -1))
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        info: dict[str, Any] = {}
        if terminated or truncated:
            info["episode"] = {k: float(v[0]) for k, v in result.episode.items()}
        return result.observation[0], float(result.reward[0]), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._render_fn is None:
            return None
        return self._render_fn(self.batched)

    def close(self) -> None:
        self.batched.close()
