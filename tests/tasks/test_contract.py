"""The contract every installed task meets: make, reset, step, shapes, finite values, seeding."""

from __future__ import annotations

import numpy as np
import pytest

from curriculum_rl import BatchedEnv, list_tasks, load_task
from curriculum_rl.envs.batched import episode_keys
from curriculum_rl.run_objects import build_curriculum, required_params, resolve_env_config

STEPS = 30


def _make(name: str, num_envs: int = 3, seed: int = 0) -> tuple[object, BatchedEnv]:
    plugin = load_task(name)
    stage = build_curriculum(plugin, {"name": "default"}).stages[-1]
    env = plugin.make_env(num_envs, stage.params, resolve_env_config(plugin, {}), seed)
    return plugin, env


def _rollout(env: BatchedEnv, seed: int, steps: int = STEPS) -> list[np.ndarray]:
    env.seed(seed)
    obs = [env.reset()]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        result = env.step(rng.uniform(-1, 1, (env.num_envs, env.action_size)).astype(np.float32))
        obs.append(result.observation)
        done = result.terminated | result.truncated
        if done.any():
            obs.append(env.reset(done))
    return obs


@pytest.fixture(params=list_tasks())
def task(request):
    return request.param


def test_make_reset_step_shapes_and_finite_values(task):
    plugin, env = _make(task)
    try:
        assert isinstance(env, BatchedEnv)
        obs = env.reset()
        assert obs.shape == (3, env.observation_size) and obs.dtype == np.float32
        assert np.isfinite(obs).all()
        assert env.max_episode_steps > 0
        assert set(env.metric_names) <= {m.name for m in plugin.metrics}
        for _ in range(STEPS):
            action = np.random.default_rng(1).uniform(-1, 1, (3, env.action_size))
            result = env.step(action.astype(np.float32))
            assert result.observation.shape == obs.shape and np.isfinite(result.observation).all()
            assert result.reward.shape == (3,) and np.isfinite(result.reward).all()
            assert result.terminated.dtype == bool and result.truncated.dtype == bool
            assert set(episode_keys(env)) <= set(result.episode)
            done = result.terminated | result.truncated
            if done.any():
                env.reset(done)
        # out-of-range actions are the env's to clip
        assert np.isfinite(env.step(np.full((3, env.action_size), 5.0, np.float32)).reward).all()
    finally:
        env.close()


def test_seeding_is_deterministic(task):
    _, a = _make(task)
    _, b = _make(task)
    try:
        for x, y in zip(_rollout(a, 7), _rollout(b, 7), strict=True):
            np.testing.assert_array_equal(x, y)
        first, other = _rollout(a, 7), _rollout(a, 8)
        assert any(not np.array_equal(x, y) for x, y in zip(first, other, strict=False))
    finally:
        a.close()
        b.close()


def test_every_curriculum_stage_params_build_an_env(task):
    plugin = load_task(task)
    config = resolve_env_config(plugin, {})
    for name, generator in plugin.curricula.items():
        if required_params(generator):  # nothing to build without them (see test_config.py)
            continue
        for stage in build_curriculum(plugin, {"name": name}).stages:
            env = plugin.make_env(1, stage.params, config, 0)
            env.set_params(stage.params)
            assert np.isfinite(env.reset()).all(), (name, stage.name)
            env.close()
