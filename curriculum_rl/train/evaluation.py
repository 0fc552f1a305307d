"""Deterministic evaluation of the LSTM policy on a dedicated batched env."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from curriculum_rl.envs.batched import CONDITION, BatchedEnv, episode_keys
from curriculum_rl.models.recurrent import RecurrentActor


@dataclass
class EvalResult:
    """Per-episode statistics of one evaluation.

    Attributes:
        episodes: statistic name -> ``[episodes]`` array (``solved_fraction``, ``episode_length``...).
        condition_names: names of the ``condition`` values, if the task has conditions.
    """

    episodes: dict[str, np.ndarray]
    condition_names: tuple[str, ...] = ()

    def summary(self, prefix: str = "eval/") -> dict[str, float]:
        """Means (and SEMs of the task metrics) keyed ``<prefix><name>``, plus per condition."""
        out: dict[str, float] = {}
        for name, values in self.episodes.items():
            if name == CONDITION:
                continue
            out[f"{prefix}{name}"] = float(values.mean())
            out[f"{prefix}{name}_sem"] = _sem(values)
        if self.condition_names and CONDITION in self.episodes:
            cond = self.episodes[CONDITION].astype(int)
            for i, cname in enumerate(self.condition_names):
                sel = cond == i
                if not sel.any():
                    continue
                for name, values in self.episodes.items():
                    if name in (CONDITION,):
                        continue
                    out[f"{prefix}{cname}/{name}"] = float(values[sel].mean())
                out[f"{prefix}{cname}/episodes"] = float(sel.sum())
        return out


def _sem(values: np.ndarray) -> float:
    if values.size < 2:
        return float("nan")
    return float(values.std(ddof=1) / math.sqrt(values.size))


@torch.no_grad()
def run_episodes(
    env: BatchedEnv,
    actor: RecurrentActor,
    episodes: int,
    seed: int,
    action_transform: Callable[[np.ndarray], np.ndarray] | None = None,
    on_step: Callable[[dict[str, np.ndarray]], None] | None = None,
) -> dict[str, np.ndarray]:
    """Run ``episodes`` episodes with the policy's mean action; return per-episode statistics.

    Episodes are split evenly over the env's ``num_envs`` envs, which all run in lockstep; an env
    that has done its share idles (its steps are discarded). Re-seeding with ``seed`` first makes
    every evaluation see the same episode conditions.

    Args:
        env: the evaluation env (its params already set).
        actor: the policy network (step mode, deterministic).
        episodes: number of episodes to collect (rounded up to a multiple of ``num_envs``).
        seed: env seed.
        action_transform: applied to the ``[N, A]`` actions before the env (e.g. CSI projection).
        on_step: called after every step with the arrays of that step (for dataset recording).
    """
    n = env.num_envs
    per_env = max(1, math.ceil(episodes / n))
    env.seed(seed)
    obs = env.reset()
    keys = episode_keys(env)
    stats = {k: [] for k in keys}
    done_count = np.zeros(n, dtype=np.int64)
    h = torch.zeros(n, *actor.trunk.state_shape)
    c = torch.zeros_like(h)
    is_init = torch.ones(n, 1, dtype=torch.bool)
    while (done_count < per_env).any():
        loc, _, h, c = actor.step(torch.from_numpy(obs), h, c, is_init)
        action = loc.numpy()
        if action_transform is not None:
            action = action_transform(action)
        result = env.step(action)
        if on_step is not None:
            on_step({"observation": obs, "action": action, "reward": result.reward})
        done = result.terminated | result.truncated
        active = done_count < per_env
        for i in np.flatnonzero(done & active):
            for k in keys:
                stats[k].append(float(result.episode[k][i]))
        done_count += done
        obs = result.observation
        if done.any():
            obs = env.reset(done)
        is_init = torch.from_numpy(done).unsqueeze(-1)
    return {k: np.asarray(v) for k, v in stats.items()}


def evaluate(
    make_env: Callable[[int], BatchedEnv],
    actor: RecurrentActor,
    params_list: Sequence[object],
    episodes: int,
    num_envs: int,
    seed: int,
    condition_names: tuple[str, ...] = (),
    env: BatchedEnv | None = None,
) -> list[EvalResult]:
    """Evaluate ``actor`` on each params set in ``params_list`` (one result each).

    ``env`` may be passed to reuse an evaluation env between calls; it is created with
    ``make_env(num_envs)`` otherwise (and closed afterwards).
    """
    own = env is None
    env = env if env is not None else make_env(num_envs)
    try:
        results = []
        for params in params_list:
            env.set_params(params)
            stats = run_episodes(env, actor, episodes, seed)
            results.append(EvalResult(stats, condition_names))
        return results
    finally:
        if own:
            env.close()
