"""Deterministic evaluation of the LSTM policy on a dedicated batched env."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from curriculum_rl.envs.batched import CONDITION, BatchedEnv, StepResult, episode_keys
from curriculum_rl.models.recurrent import RecurrentActor


@dataclass
class EvalResult:
    """Per-episode statistics of one evaluation.

    Attributes:
        episodes: statistic name -> ``[episodes]`` array (``solved_fraction``, ...).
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


Forward = Callable[..., tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]]
"""``forward(actor, obs, h, c, is_init) -> (loc, h_next, c_next, layers)``: one policy step that
may also return intermediate outputs (the rollout recorder's per-layer activations)."""


def _actor_forward(
    actor: RecurrentActor, obs: torch.Tensor, h: torch.Tensor, c: torch.Tensor, is_init: Any
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
    loc, _, h, c = actor.step(obs, h, c, is_init)
    return loc, h, c, {}


def episode_quotas(episodes: int, num_envs: int, *, exact: bool = False) -> np.ndarray:
    """Episodes each env collects: ``ceil(episodes / num_envs)`` each (at least one), or, with
    ``exact``, ``episodes`` in all, the first ``episodes % num_envs`` envs taking one more."""
    if exact:
        base, extra = divmod(int(episodes), num_envs)
        return base + (np.arange(num_envs) < extra).astype(np.int64)
    return np.full(num_envs, max(1, math.ceil(episodes / num_envs)), dtype=np.int64)


@dataclass
class PolicyStep:
    """One lockstep step of all ``N`` envs, as :func:`iter_policy_steps` yields it.

    It is yielded after ``env.step`` and before the finished envs are reset, so the env still
    holds the state of that step and of the episodes that just ended (``step_record`` /
    ``episode_record`` read them).

    Attributes:
        observation: ``[N, D]`` the policy's input at this step.
        policy_action: ``[N, A]`` the policy's mean action.
        action: ``[N, A]`` what the env received (after ``action_transform``).
        result: the env's :class:`~curriculum_rl.envs.batched.StepResult`.
        done: ``[N]`` episodes that ended at this step.
        counted: ``[N]`` ended episodes that count towards their env's quota.
        layers: intermediate outputs returned by the ``forward`` function (``[N, ...]`` each).
    """

    observation: np.ndarray
    policy_action: np.ndarray
    action: np.ndarray
    result: StepResult
    done: np.ndarray
    counted: np.ndarray
    layers: dict[str, np.ndarray]


def iter_policy_steps(
    env: BatchedEnv,
    actor: RecurrentActor,
    quotas: np.ndarray,
    seed: int,
    action_transform: Callable[[np.ndarray], np.ndarray] | None = None,
    forward: Forward | None = None,
) -> Iterator[PolicyStep]:
    """Run the policy's mean action on every env in lockstep until env ``i`` has finished
    ``quotas[i]`` episodes; yield every step (see :class:`PolicyStep`).

    The env is re-seeded with ``seed`` and reset first. An env that has met its quota keeps
    stepping with the others (its episodes are not ``counted``).
    """
    n = env.num_envs
    quotas = np.asarray(quotas, dtype=np.int64).reshape(n)
    forward = _actor_forward if forward is None else forward
    env.seed(seed)
    obs = env.reset()
    done_count = np.zeros(n, dtype=np.int64)
    h = torch.zeros(n, *actor.trunk.state_shape)
    c = torch.zeros_like(h)
    is_init = torch.ones(n, 1, dtype=torch.bool)
    while (done_count < quotas).any():
        with torch.no_grad():
            loc, h, c, layers = forward(actor, torch.from_numpy(obs), h, c, is_init)
        policy_action = loc.numpy()
        action = policy_action if action_transform is None else action_transform(policy_action)
        result = env.step(action)
        done = result.terminated | result.truncated
        counted = done & (done_count < quotas)
        arrays = {k: v.numpy() for k, v in layers.items()}
        yield PolicyStep(obs, policy_action, action, result, done, counted, arrays)
        done_count += done
        obs = result.observation
        if done.any():
            obs = env.reset(done)
        is_init = torch.from_numpy(done).unsqueeze(-1)


def run_episodes(
    env: BatchedEnv,
    actor: RecurrentActor,
    episodes: int,
    seed: int,
    action_transform: Callable[[np.ndarray], np.ndarray] | None = None,
    on_step: Callable[[dict[str, np.ndarray]], None] | None = None,
    exact: bool = False,
) -> dict[str, np.ndarray]:
    """Run ``episodes`` episodes with the policy's mean action; return per-episode statistics.

    Episodes are split evenly over the env's ``num_envs`` envs, which all run in lockstep; an env
    that has done its share idles (its steps are discarded). Re-seeding with ``seed`` first makes
    every evaluation see the same episode conditions.

    Args:
        env: the evaluation env (its params already set).
        actor: the policy network (step mode, deterministic).
        episodes: number of episodes to collect (rounded up to a multiple of ``num_envs`` unless
            ``exact``).
        seed: env seed.
        action_transform: applied to the ``[N, A]`` actions before the env (e.g. CSI projection).
        on_step: called after every step with the arrays of that step (observation, action as
            sent to the env, reward).
        exact: collect exactly ``episodes`` episodes (see :func:`episode_quotas`).
    """
    keys = episode_keys(env)
    stats: dict[str, list[float]] = {k: [] for k in keys}
    quotas = episode_quotas(episodes, env.num_envs, exact=exact)
    for step in iter_policy_steps(env, actor, quotas, seed, action_transform):
        if on_step is not None:
            reward = step.result.reward
            on_step({"observation": step.observation, "action": step.action, "reward": reward})
        for i in np.flatnonzero(step.counted):
            for k in keys:
                stats[k].append(float(step.result.episode[k][i]))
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


class StageEvaluator:
    """The training loop's evaluations: ``eval/*`` on the current stage and, with
    ``eval.final_task``, ``eval/final/*`` on the curriculum's last stage, in one env kept for
    the run (``eval_cfg``: the run's ``eval`` config)."""

    def __init__(self, plugin: Any, env_config: Any, eval_cfg: Any) -> None:
        self.plugin, self.env_config, self.cfg = plugin, env_config, eval_cfg
        self._env: BatchedEnv | None = None

    def evaluate(self, actor: RecurrentActor, curriculum: Any) -> dict[str, float]:
        cfg = self.cfg
        params = [curriculum.stage.params]
        with_final = bool(cfg.final_task) and not curriculum.is_last
        if with_final:
            params.append(curriculum.stages[-1].params)
        if self._env is None:
            self._env = self.plugin.make_env(
                int(cfg.num_envs), params[0], self.env_config, int(cfg.seed)
            )
        results = evaluate(
            None,
            actor,
            params,
            int(cfg.episodes),
            int(cfg.num_envs),
            int(cfg.seed),
            self.plugin.condition_names,
            env=self._env,
        )
        out = results[0].summary("eval/")
        if with_final:
            out.update(results[1].summary("eval/final/"))
        elif cfg.final_task:  # on the last stage the current stage is the final task
            out.update(results[0].summary("eval/final/"))
        return out

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
