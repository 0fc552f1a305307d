"""Gymnasium ids of installed tasks: ``gymnasium.make("curriculum_rl/BaodingP1-v0")`` and
``gymnasium.make_vec(id, num_envs=N)`` build a task's variant through its plugin, behind the
views of :mod:`curriculum_rl.envs.gym_adapter`. A task package registers its ids on import
(:func:`register_gym_ids`)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from curriculum_rl.envs.gym_adapter import GymTaskEnv, GymTaskVectorEnv
from curriculum_rl.registry import load_task
from curriculum_rl.run_objects import resolve_env_config


def _variant_env(task: str, variant: str, env_config: dict[str, Any] | None) -> tuple:
    """``(plugin, params, env config)`` of a task variant."""
    plugin = load_task(task)
    if variant not in plugin.variants:
        raise ValueError(
            f"task {task!r} has no variant {variant!r}; variants: {', '.join(plugin.variants)}"
        )
    return plugin, plugin.variants[variant], resolve_env_config(plugin, env_config or {})


def make_gym_vector_env(
    task: str,
    variant: str,
    num_envs: int = 1,
    env_config: dict[str, Any] | None = None,
    seed: int = 0,
    **_: Any,
) -> GymTaskVectorEnv:
    """``num_envs`` envs of ``task``'s ``variant`` in one batched env (a gymnasium vector entry
    point: ``gymnasium.make_vec(id, num_envs=16)``)."""
    plugin, params, config = _variant_env(task, variant, env_config)
    return GymTaskVectorEnv(plugin.make_env(int(num_envs), params, config, seed))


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
    plugin, params, config = _variant_env(task, variant, env_config)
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
                entry_point="curriculum_rl.gym_ids:make_gym_env",
                vector_entry_point="curriculum_rl.gym_ids:make_gym_vector_env",
                kwargs={"task": task, "variant": variant},
                disable_env_checker=False,
            )
