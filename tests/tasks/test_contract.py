"""The contract every installed task meets: make, reset, step, shapes, dtypes, finite values,
episode statistics, seeding, params applied at episode starts only, every stage and variant
buildable (docs/writing-a-task.md lists the checks in words)."""

from __future__ import annotations

import numpy as np
import pytest

from curriculum_rl import BatchedEnv, TaskPlugin, list_tasks, load_task
from curriculum_rl.envs.batched import episode_keys
from curriculum_rl.run_objects import build_curriculum, required_params, resolve_env_config

STEPS = 30


def _make(name: str, num_envs: int = 3, seed: int = 0) -> tuple[object, BatchedEnv]:
    """The task's env with its default curriculum's last stage (the task itself)."""
    plugin = load_task(name)
    stage = build_curriculum(plugin, {"name": "default"}).stages[-1]
    env = plugin.make_env(num_envs, stage.params, resolve_env_config(plugin, {}), seed)
    return plugin, env


def _actions(env: BatchedEnv, steps: int = STEPS) -> list[np.ndarray]:
    """``steps`` random actions in [-1, 1], the same whatever the env's seed."""
    rng = np.random.default_rng(1)
    shape = (env.num_envs, env.action_size)
    return [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(steps)]


def _rollout(env: BatchedEnv, seed: int | None = None, steps: int = STEPS) -> list[np.ndarray]:
    """The observations of a rollout from ``reset`` (after ``env.seed(seed)`` unless ``None``),
    done envs reset at once."""
    if seed is not None:
        env.seed(seed)
    obs = [env.reset()]
    for action in _actions(env, steps):
        result = env.step(action)
        obs.append(result.observation)
        done = result.terminated | result.truncated
        if done.any():
            obs.append(env.reset(done))
    return obs


def _steps(env: BatchedEnv, actions: list[np.ndarray]) -> list[np.ndarray]:
    """Every step's observations, rewards, flags and episode statistics (env index first), with
    no resets."""
    out = []
    for action in actions:
        r = env.step(action)
        out += [r.observation, r.reward, r.terminated, r.truncated]
        out += [np.asarray(r.episode[key]) for key in sorted(r.episode)]
    return out


def _assert_same(first: list[np.ndarray], second: list[np.ndarray]) -> None:
    assert len(first) == len(second)
    for x, y in zip(first, second, strict=True):
        np.testing.assert_array_equal(x, y)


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
        for action in _actions(env):
            result = env.step(action)
            assert result.observation.shape == obs.shape and np.isfinite(result.observation).all()
            assert result.observation.dtype == np.float32
            assert result.reward.shape == (3,) and result.reward.dtype == np.float32
            assert np.isfinite(result.reward).all()
            assert result.terminated.dtype == bool and result.truncated.dtype == bool
            assert result.terminated.shape == result.truncated.shape == (3,)
            # every statistic episode_keys names, and no other, one value per env
            assert set(result.episode) == set(episode_keys(env))
            assert all(np.shape(v) == (3,) for v in result.episode.values())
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
    _, built_with_7 = _make(task, seed=7)
    try:
        _assert_same(_rollout(a, 7), _rollout(b, 7))
        # seed() re-seeds an env as if it had been built with that seed
        _assert_same(_rollout(built_with_7), _rollout(a, 7))
        # another seed, the same actions: another rollout
        first, other = _rollout(a, 7), _rollout(a, 8)
        assert any(not np.array_equal(x, y) for x, y in zip(first, other, strict=False))
    finally:
        for env in (a, b, built_with_7):
            env.close()


def _two_params(plugin: TaskPlugin) -> tuple[object, object]:
    """Params to switch between: the default curriculum's first and last stage (a variant where
    those are the same)."""
    stages = build_curriculum(plugin, {"name": "default"}).stages
    old, new = stages[0].params, stages[-1].params
    if old == new:
        new = next((v for v in plugin.variants.values() if v != old), new)
    return old, new


def test_params_apply_at_episode_starts_only(task):
    """``set_params`` changes no running episode; ``reset(mask)`` starts the masked envs'
    episodes with the new params and leaves the others running; after ``seed(s)`` and a reset
    of every env (by mask, or ``reset()``) the env runs exactly as one built with the new params
    and seed ``s``, and so again after switching back."""
    plugin = load_task(task)
    old, new = _two_params(plugin)
    config = resolve_env_config(plugin, {})
    switched, kept = (plugin.make_env(3, old, config, 0) for _ in range(2))
    envs = [switched, kept]
    try:
        actions = _actions(switched, 24)
        switched.reset()
        kept.reset()
        _assert_same(_steps(switched, actions[:4]), _steps(kept, actions[:4]))
        switched.set_params(new)
        _assert_same(_steps(switched, actions[4:12]), _steps(kept, actions[4:12]))
        mask = np.array([True, False, False])
        after = [switched.reset(mask), *_steps(switched, actions[12:])]
        before = [kept.reset(mask), *_steps(kept, actions[12:])]
        _assert_same([x[1:] for x in after], [x[1:] for x in before])  # envs 1, 2 ran on
        if new != old:  # env 0's new episode runs with the new params
            assert any(not np.array_equal(x[0], y[0]) for x, y in zip(after, before, strict=True))
        # the new params through a masked reset, then back (randomised physics undone, say)
        for params, seed, every in ((new, 5, np.ones(3, bool)), (old, 6, None)):
            fresh = plugin.make_env(3, params, config, seed)
            envs.append(fresh)
            switched.set_params(params)
            switched.seed(seed)
            ours = [switched.reset(every), *_steps(switched, actions)]
            _assert_same(ours, [fresh.reset(), *_steps(fresh, actions)])
    finally:
        for env in envs:
            env.close()


def test_every_curriculum_stage_and_variant_builds_an_env(task):
    plugin = load_task(task)
    config = resolve_env_config(plugin, {})
    params = [(f"variant {name}", p) for name, p in plugin.variants.items()]
    for name, generator in plugin.curricula.items():
        if required_params(generator):  # nothing to build without them (see test_config.py)
            continue
        stages = build_curriculum(plugin, {"name": name}).stages
        params += [(f"{name}/{stage.name}", stage.params) for stage in stages]
    for where, p in params:
        env = plugin.make_env(1, p, config, 0)
        env.set_params(p)
        assert np.isfinite(env.reset()).all(), where
        env.close()
