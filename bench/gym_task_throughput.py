"""What the gymnasium task adapter costs: its steps/s against the same env stepped bare.

For each gymnasium id and env count ``N`` this measures, in alternating segments so that load
from other processes hits both alike:

* **bare**: ``N`` envs from ``gymnasium.make(id)`` stepped one after another in a Python loop
  with uniform random actions (drawn for all ``N`` at once, as for the task), each reset when its
  episode ends (what a hand-written loop over the env costs);
* **task**: the ``gym`` task's :class:`~curriculum_rl.gymnasium_task.env.GymBatchedEnv` of the
  same ``N`` envs (``vectorization=sync``), stepped with uniform random actions in [-1, 1] and
  ``reset(done)`` after each step, as the trainer's collector drives it;

and prints env steps/s of both and their ratio (median and quartiles over segments). Usage::

    python bench/gym_task_throughput.py
    python bench/gym_task_throughput.py --ids Hopper-v5 --num-envs 1 16 --rounds 20
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import gymnasium as gym
import numpy as np

from curriculum_rl import load_task
from curriculum_rl.run_objects import resolve_env_config


def _bare_segment(envs: list[gym.Env], rng: np.random.Generator, steps: int) -> float:
    space = envs[0].action_space
    shape = (len(envs), *space.shape)
    start = time.perf_counter()
    for _ in range(steps):
        # one draw per step for all envs, as for the task, so that sampling costs both alike
        actions = rng.uniform(space.low, space.high, shape).astype(space.dtype)
        for env, action in zip(envs, actions, strict=True):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
    return steps * len(envs) / (time.perf_counter() - start)


def _task_segment(env, rng: np.random.Generator, steps: int) -> float:
    shape = (env.num_envs, env.action_size)
    start = time.perf_counter()
    for _ in range(steps):
        result = env.step(rng.uniform(-1, 1, shape).astype(np.float32))
        done = result.terminated | result.truncated
        if done.any():
            env.reset(done)
    return steps * env.num_envs / (time.perf_counter() - start)


def measure(env_id: str, num_envs: int, rounds: int, steps: int) -> dict[str, np.ndarray]:
    """Steps/s of both, one value per segment."""
    plugin = load_task("gym")
    config = resolve_env_config(plugin, {"id": env_id})
    task = plugin.make_env(num_envs, plugin.base_params(config), config, 0)
    bare = [gym.make(env_id) for _ in range(num_envs)]
    for i, env in enumerate(bare):
        env.reset(seed=i)
    task.reset()
    rng = np.random.default_rng(0)
    per_env = max(1, steps // num_envs)
    _bare_segment(bare, rng, per_env)  # warm-up
    _task_segment(task, rng, per_env)
    out: dict[str, list[float]] = {"bare": [], "task": []}
    try:
        for r in range(rounds):
            order = ("bare", "task") if r % 2 == 0 else ("task", "bare")
            for kind in order:
                if kind == "bare":
                    out[kind].append(_bare_segment(bare, rng, per_env))
                else:
                    out[kind].append(_task_segment(task, rng, per_env))
    finally:
        task.close()
        for env in bare:
            env.close()
    return {k: np.asarray(v) for k, v in out.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--ids", nargs="+", default=["InvertedDoublePendulum-v5", "Hopper-v5", "Reacher-v5"]
    )
    parser.add_argument("--num-envs", nargs="+", type=int, default=[1, 16])
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--steps", type=int, default=4000, help="env steps per segment")
    args = parser.parse_args()
    print(f"CPU: {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    print("| gym id | envs | bare steps/s | task steps/s | task / bare (quartiles) |")
    print("|---|---|---|---|---|")
    for env_id in args.ids:
        for n in args.num_envs:
            res = measure(env_id, n, args.rounds, args.steps)
            ratio = res["task"] / res["bare"]
            q1, med, q3 = np.percentile(ratio, [25, 50, 75])
            print(
                f"| `{env_id}` | {n} | {np.median(res['bare']):,.0f} | "
                f"{np.median(res['task']):,.0f} | {med:.2f} ({q1:.2f}-{q3:.2f}) |",
                flush=True,
            )


if __name__ == "__main__":
    main()
