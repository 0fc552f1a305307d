"""N copies of a gymnasium env behind the :class:`~curriculum_rl.envs.batched.BatchedEnv` contract.

The copies run through gymnasium's vector API (``SyncVectorEnv`` in process, or
``AsyncVectorEnv``, one subprocess each) with autoreset disabled, so that, as the contract says,
an env whose episode ended keeps its terminal observation until ``reset(mask)`` and stage params
apply at episode starts only. Each copy is a :class:`StagedEnv`: it takes the stage's constructor
keywords and attributes through a reserved reset option and rebuilds its env when the keywords
change, so the same code serves both vector classes (the async copies live in other processes).

Actions in ``[-1, 1]`` are mapped linearly onto the env's ``Box`` bounds (passed through where a
bound is infinite). Observations are flattened to ``float32`` vectors. Episode statistics
(return, length, the success metric and the named ``info`` metrics) are accumulated here, per
env, from the vector env's batched ``info``.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

from curriculum_rl.envs.batched import EPISODE_LENGTH, EPISODE_RETURN, UNSTABLE, StepResult
from curriculum_rl.gymnasium_task.config import EpisodeMetric, GymEnvConfig, check_config
from curriculum_rl.gymnasium_task.params import GymParams, default_params

# The reset option that carries a stage's keywords and attributes to a StagedEnv.
STAGE_OPTION = "curriculum_rl_stage"
# The info keys in which a StagedEnv reports how a step ended (see StagedEnv.step).
TERMINATED, TRUNCATED = "curriculum_rl_terminated", "curriculum_rl_truncated"


def _make(env_id: str, kwargs: Mapping[str, Any], max_episode_steps: int | None) -> gym.Env:
    env = gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)
    if not isinstance(env.action_space, gym.spaces.Box):
        env.close()
        raise ValueError(
            f"{env_id}: action space {env.action_space} is not a Box; the Gaussian policy needs "
            "continuous actions"
        )
    space = env.observation_space
    if not (isinstance(space, gym.spaces.Box) and len(space.shape) == 1):
        env = gym.wrappers.FlattenObservation(env)
    return env


def set_attribute(target: Any, path: str, value: Any) -> None:
    """Set ``target.<path>`` (dotted); numpy arrays are written in place (``model.opt.gravity``)."""
    *parents, last = path.split(".")
    owner = functools.reduce(getattr, parents, target)
    if not hasattr(owner, last):
        raise AttributeError(
            f"{type(target).__name__} has no attribute {path!r} (an `attribute` knob sets an "
            "existing attribute of the unwrapped env)"
        )
    current = getattr(owner, last)
    if isinstance(current, np.ndarray):
        current[...] = value
    else:
        setattr(owner, last, value)


class StagedEnv(gym.Env):
    """One gymnasium env whose constructor keywords and attributes follow the curriculum stage.

    ``reset(options={STAGE_OPTION: {"kwargs": ..., "attributes": ...}, ...})`` rebuilds the env
    when the keywords differ from those it was built with (an env rebuilt without a reset seed
    is seeded from this env's own generator, so runs stay deterministic), sets the attributes on
    the unwrapped env and passes the other options on to its ``reset``.

    ``step`` reports the episode's end in ``info`` (:data:`TERMINATED`, :data:`TRUNCATED`) and
    returns ``terminated = truncated = False`` to the vector env: with autoreset disabled,
    gymnasium's vector envs refuse to step an ended env again, while the ``BatchedEnv`` contract
    lets the trainer step it until it resets it. After the end, ``step`` repeats the terminal
    observation with reward 0 instead of stepping the env past its end.
    """

    def __init__(
        self,
        env_id: str,
        kwargs: Mapping[str, Any],
        max_episode_steps: int | None,
        stage_kwargs: Mapping[str, Any] | None = None,
    ) -> None:
        self._id, self._max_steps = env_id, max_episode_steps
        self._base_kwargs = dict(kwargs)
        self._kwargs = {**kwargs, **(stage_kwargs or {})}  # built with the first stage's
        self.env = _make(env_id, self._kwargs, max_episode_steps)
        self.observation_space = self.env.observation_space
        self.action_space = self.env.action_space
        self.metadata = self.env.metadata
        self.render_mode = self.env.render_mode
        self._ended: tuple[Any, bool, bool] | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)  # our own generator: seeds for rebuilt envs
        options = dict(options or {})
        stage = options.pop(STAGE_OPTION, {})
        kwargs = {**self._base_kwargs, **stage.get("kwargs", {})}
        if kwargs != self._kwargs:
            self._rebuild(kwargs)
            if seed is None:
                seed = int(self.np_random.integers(2**31))
        for path, value in stage.get("attributes", {}).items():
            set_attribute(self.env.unwrapped, path, value)
        self._ended = None
        return self.env.reset(seed=seed, options=options or None)

    def _rebuild(self, kwargs: dict[str, Any]) -> None:
        env = _make(self._id, kwargs, self._max_steps)
        if env.observation_space != self.observation_space or (
            env.action_space != self.action_space
        ):
            env.close()
            raise ValueError(
                f"{self._id} built with {kwargs} has other spaces (observation "
                f"{env.observation_space}, action {env.action_space}) than with "
                f"{self._kwargs}; a `kwarg` knob may not change them"
            )
        self.env.close()
        self.env, self._kwargs = env, kwargs

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._ended is not None:
            obs, terminated, truncated = self._ended
            return obs, 0.0, False, False, {TERMINATED: terminated, TRUNCATED: truncated}
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self._ended = (obs, bool(terminated), bool(truncated))
        info = {**info, TERMINATED: bool(terminated), TRUNCATED: bool(truncated)}
        return obs, reward, False, False, info

    def render(self) -> Any:
        return self.env.render()

    def close(self) -> None:
        self.env.close()


class _MetricAccumulator:
    """One ``info`` metric reduced over each env's running episode."""

    def __init__(self, name: str, spec: EpisodeMetric, num_envs: int) -> None:
        self.name, self.spec = name, spec
        self.value = np.zeros(num_envs)
        self.count = np.zeros(num_envs, dtype=np.int64)
        self.reduce = {
            "sum": np.add,
            "mean": np.add,
            "max": np.maximum,
            "min": np.minimum,
            "last": lambda old, new: new,
        }[spec.reduce]

    def start(self, mask: np.ndarray) -> None:
        self.value[mask] = 0.0
        self.count[mask] = 0

    def add(self, infos: Mapping[str, Any], live: np.ndarray) -> None:
        key = self.spec.key
        if key not in infos:
            return
        rows = live & np.asarray(infos.get(f"_{key}", live), dtype=bool)
        if not rows.any():
            return
        new = np.asarray(infos[key])[rows].astype(np.float64)
        first = self.count[rows] == 0
        old = self.value[rows]
        self.value[rows] = np.where(first, new, self.reduce(old, new))
        self.count[rows] += 1

    def episode_value(self, env_id: str, ended: np.ndarray, unstable: np.ndarray) -> np.ndarray:
        missing = ended & ~unstable & (self.count == 0)
        if missing.any():
            raise ValueError(
                f"{env_id}: info key {self.spec.key!r} (metric {self.name!r}) appeared at no step "
                "of an episode; name a key the env puts in its info, or use source: survived"
            )
        value = self.value / np.maximum(self.count, 1) if self.spec.reduce == "mean" else self.value
        return _threshold(value, self.spec)


def _threshold(value: np.ndarray, spec: EpisodeMetric) -> np.ndarray:
    if spec.above is not None:
        return (value > spec.above).astype(np.float64)
    if spec.below is not None:
        return (value < spec.below).astype(np.float64)
    return value


class GymBatchedEnv:
    """``num_envs`` copies of ``config.id`` as one :class:`BatchedEnv` (see the module docstring).

    Args:
        num_envs: copies.
        params: the stage params (knob values) of the first episodes.
        config: the task's env options.
        seed: base seed (each copy gets its own seed from it).
    """

    has_conditions = False

    def __init__(
        self, num_envs: int, params: GymParams | None, config: GymEnvConfig, seed: int = 0
    ) -> None:
        check_config(config)
        self.config = config
        self.num_envs = num_envs
        self._params = params if params is not None else default_params(config.knobs)
        self._check_params(self._params)
        factory = functools.partial(
            StagedEnv,
            config.id,
            dict(config.kwargs),
            config.max_episode_steps,
            self._knob_settings()["kwarg"],  # built with the first stage's keywords
        )
        fns = [factory] * num_envs
        if config.vectorization == "async":
            self.vector: gym.vector.VectorEnv = AsyncVectorEnv(
                fns, autoreset_mode=AutoresetMode.DISABLED, context="spawn"
            )
        else:
            self.vector = SyncVectorEnv(fns, autoreset_mode=AutoresetMode.DISABLED, copy=False)
        single_obs = self.vector.single_observation_space
        action_space = self.vector.single_action_space
        self.observation_size = int(gym.spaces.flatdim(single_obs))
        self.action_size = int(np.prod(action_space.shape))
        low = np.asarray(action_space.low, np.float64).reshape(-1)
        high = np.asarray(action_space.high, np.float64).reshape(-1)
        finite = np.isfinite(low) & np.isfinite(high)
        self._action_shape = action_space.shape
        self._action_dtype = action_space.dtype
        self._center = np.where(finite, (high + low) / 2, 0.0).astype(np.float32)
        self._half = np.where(finite, (high - low) / 2, 1.0).astype(np.float32)
        self.max_episode_steps = self._step_limit()
        self.metric_names = ("success", *config.metrics)
        self._specs = {"success": config.success, **config.metrics}
        self._metrics = {
            name: _MetricAccumulator(name, spec, num_envs)
            for name, spec in self._specs.items()
            if spec.kind == "info"
        }
        n = num_envs
        self.obs = np.zeros((n, self.observation_size), np.float32)
        self._done = np.ones(n, dtype=bool)
        self._terminated = np.zeros(n, dtype=bool)
        self._truncated = np.zeros(n, dtype=bool)
        self._return = np.zeros(n)
        self._length = np.zeros(n)
        self._unstable = np.zeros(n)
        self._seeds: list[int | None] = [None] * n
        self.seed(seed)

    def _step_limit(self) -> int:
        if self.config.max_episode_steps is not None:
            return int(self.config.max_episode_steps)
        module, _, name = self.config.id.rpartition(":")
        if module:  # as gymnasium.make does: the module registers the id
            importlib.import_module(module)
        limit = gym.spec(name).max_episode_steps
        if limit is None:
            raise ValueError(
                f"{self.config.id} has no registered max_episode_steps; set "
                "task.env.max_episode_steps"
            )
        return int(limit)

    def _check_params(self, params: Any) -> None:
        if not isinstance(params, GymParams) or set(params.knob_values()) != set(self.config.knobs):
            raise TypeError(
                f"stage params {params!r} do not match the task's knobs "
                f"{sorted(self.config.knobs)} (task.env.knobs)"
            )

    def seed(self, seed: int) -> None:
        """Every copy's next reset uses its own seed drawn from ``seed``."""
        seeds = np.random.SeedSequence(seed).generate_state(self.num_envs)
        self._seeds = [int(s) for s in seeds]

    def set_params(self, params: Any) -> None:
        """Knob values used from each copy's next episode start on."""
        self._check_params(params)
        self._params = params

    def _knob_settings(self) -> dict[str, dict[str, Any]]:
        """The current params by channel: ``kwarg``, ``attribute`` and ``reset`` (option) values,
        keyed by the env's own names; knobs at ``None`` are left out."""
        out: dict[str, dict[str, Any]] = {"kwarg": {}, "attribute": {}, "reset": {}}
        for name, value in self._params.knob_values().items():
            knob = self.config.knobs[name]
            if value is not None:
                out[knob.via][knob.key or name] = value
        return out

    def _reset_options(self, mask: np.ndarray) -> dict[str, Any]:
        settings = self._knob_settings()
        stage = {"kwargs": settings["kwarg"], "attributes": settings["attribute"]}
        return {**settings["reset"], STAGE_OPTION: stage, "reset_mask": mask}

    def reset(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Start new episodes where ``mask`` is true (all if ``None``)."""
        mask = np.ones(self.num_envs, bool) if mask is None else np.asarray(mask, bool)
        if mask.any():
            seeds = [s if m else None for s, m in zip(self._seeds, mask, strict=True)]
            obs, _ = self.vector.reset(seed=seeds, options=self._reset_options(mask))
            for i in np.flatnonzero(mask):
                self._seeds[i] = None
            self.obs[mask] = self._flat(obs)[mask]
            self._done[mask] = False
            self._terminated[mask] = self._truncated[mask] = False
            self._return[mask] = self._length[mask] = self._unstable[mask] = 0.0
            for metric in self._metrics.values():
                metric.start(mask)
        return self.obs.copy()

    def _flat(self, obs: Any) -> np.ndarray:
        if isinstance(obs, np.ndarray):
            return obs.reshape(self.num_envs, -1).astype(np.float32)
        return np.asarray(
            gym.spaces.flatten(self.vector.observation_space, obs), np.float32
        ).reshape(self.num_envs, -1)

    def step(self, action: np.ndarray) -> StepResult:
        """Step every copy; copies whose episode ended keep their terminal observation."""
        a = np.clip(action, -1.0, 1.0) * self._half + self._center
        a = a.reshape(self.num_envs, *self._action_shape).astype(self._action_dtype, copy=False)
        obs, reward, _, _, infos = self.vector.step(a)
        terminated, truncated = infos[TERMINATED], infos[TRUNCATED]
        obs = self._flat(obs)
        reward = np.asarray(reward, np.float64)
        live = ~self._done
        if not (np.isfinite(obs.sum()) and np.isfinite(reward.sum())):
            # the contract: an instability ends the episode with something finite returned
            unstable = live & ~(np.isfinite(obs).all(axis=1) & np.isfinite(reward))
            obs[unstable] = np.nan_to_num(obs[unstable], nan=0.0, posinf=0.0, neginf=0.0)
            reward[unstable] = 0.0
            self._unstable[unstable] = 1.0
            terminated = terminated | unstable
        if live.all():
            self.obs[:] = obs
        else:  # ended copies keep their terminal observation, earn nothing, count no step
            self.obs[live] = obs[live]
            reward[~live] = 0.0
        ended = live & (terminated | truncated)
        self._terminated |= live & terminated
        self._truncated |= ended & ~self._terminated
        self._return += reward
        self._length += live
        for metric in self._metrics.values():
            metric.add(infos, live)
        self._done |= ended
        return StepResult(
            observation=self.obs.copy(),
            reward=reward.astype(np.float32),
            terminated=self._terminated.copy(),
            truncated=self._truncated.copy(),
            episode=self._episode_stats(ended),
        )

    def _episode_stats(self, ended: np.ndarray) -> dict[str, np.ndarray]:
        stats = {
            EPISODE_RETURN: self._return.copy(),
            EPISODE_LENGTH: self._length.copy(),
            UNSTABLE: self._unstable.copy(),
        }
        survived = (self._truncated & ~self._terminated).astype(np.float64)
        for name, spec in self._specs.items():
            if spec.kind == "survived":
                stats[name] = _threshold(survived, spec)
            elif ended.any():
                stats[name] = self._metrics[name].episode_value(
                    self.config.id, ended, self._unstable > 0
                )
            else:
                stats[name] = np.zeros(self.num_envs)
        return stats

    def close(self) -> None:
        """Close every copy (and their processes, for ``async``)."""
        self.vector.close()
