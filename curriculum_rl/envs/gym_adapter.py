"""A gymnasium view of a single-env :class:`BatchedEnv`, for ``gymnasium.make`` and other libraries.

The task's ``info`` stays lean: per-episode statistics appear only on the step that ends the
episode (under ``info["episode"]``, with gymnasium's ``RecordEpisodeStatistics`` keys ``r``,
``l``, ``t`` besides the task's own, so Monitor-style tools read them), never per-step dicts.
"""

from __future__ import annotations

import time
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

    metadata = {"render_modes": ["rgb_array"], "render_fps": 40}  # set per env from its dt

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
        dt = getattr(self.batched, "dt", None)
        if dt:  # one rendered frame per control step (Baoding 40 Hz, pen and reorient 100 Hz)
            self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / float(dt)))}
        self._episode_start = time.perf_counter()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self.batched.seed(seed)
        if options and "params" in options:
            self.batched.set_params(options["params"])
        self._episode_start = time.perf_counter()
        return self.batched.reset()[0], {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        result = self.batched.step(np.asarray(action, dtype=np.float32).reshape(1, -1))
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        info: dict[str, Any] = {}
        if terminated or truncated:
            stats = {k: float(v[0]) for k, v in result.episode.items()}
            stats.update(
                r=stats["episode_return"],
                l=int(stats["episode_length"]),
                t=round(time.perf_counter() - self._episode_start, 6),
            )
            info["episode"] = stats
        return result.observation[0], float(result.reward[0]), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._render_fn is None:
            return None
        return self._render_fn(self.batched)

    def close(self) -> None:
        self.batched.close()


def make_gym_env(
    task: str,
    variant: str,
    render_mode: str | None = None,
    env_config: dict[str, Any] | None = None,
    seed: int = 0,
) -> GymTaskEnv:
    """A single env of ``task`` with the params of one of its variants (a gymnasium entry point).

    Args:
        task: installed task name.
        variant: one of the plugin's ``variants`` (e.g. ``P1``).
        render_mode: ``None`` or ``"rgb_array"`` (needs the plugin's renderer).
        env_config: overrides of the task's env config (as ``task.env.*``).
        seed: initial seed (``reset(seed=...)`` re-seeds).
    """
    from curriculum_rl.build import resolve_env_config
    from curriculum_rl.registry import load_task

    plugin = load_task(task)
    if variant not in plugin.variants:
        raise ValueError(
            f"task {task!r} has no variant {variant!r}; variants: {', '.join(plugin.variants)}"
        )
    params = plugin.variants[variant]
    config = resolve_env_config(plugin, env_config or {})
    render = None
    if plugin.render is not None:
        render = lambda env: plugin.render(env, 0)  # noqa: E731
    return GymTaskEnv(
        lambda n: plugin.make_env(n, params, config, seed),
        render_fn=render,
        render_mode=render_mode,
    )


def register_gym_ids(task: str, ids: dict[str, str]) -> None:
    """Register gymnasium ids (id -> variant) of a task; called on import of its package."""
    for env_id, variant in ids.items():
        if env_id not in gym.registry:
            gym.register(
                env_id,
                entry_point="curriculum_rl.envs.gym_adapter:make_gym_env",
                kwargs={"task": task, "variant": variant},
                disable_env_checker=False,
            )
