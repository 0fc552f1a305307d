"""Gymnasium views of a :class:`BatchedEnv`, for ``gymnasium.make`` / ``make_vec`` and other
libraries: :class:`GymTaskEnv` (one env) and :class:`GymTaskVectorEnv` (all ``N`` envs of one
batched env, ``gymnasium.make_vec(id, num_envs=N)``, stepped together as the trainer steps them).

The task's ``info`` stays lean: per-episode statistics appear only on the step that ends the
episode (under ``info["episode"]``, with gymnasium's ``RecordEpisodeStatistics`` keys ``r``,
``l``, ``t`` besides the task's own, so Monitor-style tools read them), never per-step dicts.
:class:`GymTaskEnv` steps a batched env that offers it (the MyoHand tasks) through
:class:`~curriculum_rl.envs.batched.InPlaceStepEnv`: no ``StepResult`` copies, statistics built
only when an episode ends.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from curriculum_rl.envs.batched import BatchedEnv, InPlaceStepEnv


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
        self._in_place = isinstance(self.batched, InPlaceStepEnv)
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
        batched = self.batched
        action = np.asarray(action, dtype=np.float32).reshape(1, -1)
        if self._in_place:  # no StepResult: no batch copies, statistics only at episode ends
            reward = float(batched.step_in_place(action)[0])
            terminated, truncated = bool(batched.terminated[0]), bool(batched.truncated[0])
            obs = batched.obs[0].copy()
            if not (terminated or truncated):
                return obs, reward, False, False, {}
            episode = batched.episode_stats()
        else:
            result = batched.step(action)
            terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
            obs, reward, episode = result.observation[0], float(result.reward[0]), result.episode
        info: dict[str, Any] = {}
        if terminated or truncated:
            stats = {k: float(v[0]) for k, v in episode.items()}
            stats.update(
                r=stats["episode_return"],
                l=int(stats["episode_length"]),
                t=round(time.perf_counter() - self._episode_start, 6),
            )
            info["episode"] = stats
        return obs, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._render_fn is None:
            return None
        return self._render_fn(self.batched)

    def close(self) -> None:
        self.batched.close()


class GymTaskVectorEnv(gym.vector.VectorEnv):
    """``N`` envs of one :class:`BatchedEnv` as a gymnasium vector env (next-step autoreset:
    the step after an episode ends returns that env's reset observation, reward 0 and no
    termination, and ignores its action, as gymnasium's own vector envs do by default).

    Episode statistics come on the step that ends an episode, as ``info["episode"]`` (arrays
    over the envs, with ``r``, ``l``, ``t``) and the mask ``info["_episode"]``.
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP, "render_fps": 40}

    def __init__(self, batched: BatchedEnv) -> None:
        self.batched = batched
        self.num_envs = n = batched.num_envs
        n_obs, n_act = batched.observation_size, batched.action_size
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, n)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, n)
        dt = getattr(batched, "dt", None)
        if dt:
            self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / float(dt)))}
        self._ended = np.zeros(n, dtype=bool)
        self._episode_start = np.full(n, time.perf_counter())

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            self.batched.seed(int(seed))
        if options and "params" in options:
            self.batched.set_params(options["params"])
        self._ended[:] = False
        self._episode_start[:] = time.perf_counter()
        return self.batched.reset(), {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        # Envs whose episode ended at the last step are frozen by the batched env (their
        # action is ignored); they restart below, after the others have stepped.
        restart = self._ended.copy()
        result = self.batched.step(np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1))
        obs, reward = result.observation, result.reward.astype(np.float64)
        terminated, truncated = result.terminated.copy(), result.truncated.copy()
        ended = (terminated | truncated) & ~restart
        info: dict[str, Any] = {}
        if ended.any():
            now = time.perf_counter()
            stats = {k: np.where(ended, v, 0.0) for k, v in result.episode.items()}
            stats.update(
                r=np.where(ended, result.episode["episode_return"], 0.0),
                l=np.where(ended, result.episode["episode_length"], 0).astype(np.int64),
                t=np.where(ended, np.round(now - self._episode_start, 6), 0.0),
            )
            info["episode"], info["_episode"] = stats, ended
        if restart.any():
            obs = self.batched.reset(restart)
            reward[restart] = 0.0
            terminated[restart] = truncated[restart] = False
            self._episode_start[restart] = time.perf_counter()
        self._ended = ended
        return obs, reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        self.batched.close()
