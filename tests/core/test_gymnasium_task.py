"""The gymnasium task adapter: knobs reach the envs the declared way, metrics come from info, the
BatchedEnv contract holds (terminal observations kept, params at episode starts, seeding), and
bad task configs are refused up front."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import gym_envs
import numpy as np
import pytest

from curriculum_rl import load_task
from curriculum_rl.config.errors import ConfigError
from curriculum_rl.gymnasium_task.env import GymBatchedEnv
from curriculum_rl.run_objects import build_curriculum, resolve_env_config

KNOBS = {
    "scale": {"via": "kwarg", "default": 1.0},
    "offset": {"via": "reset", "default": 0.0},
    "level": {"via": "attribute", "default": 0.0},
    "gravity_z": {"via": "attribute", "default": None, "key": "gravity"},
}
# Observation columns of gym_envs.ScriptedKnobsEnv.
STEP, ACT0, ACT1, OFFSET, LEVEL, GRAVITY_Z, SCALE, DRAW = range(8)


def _config(**overrides):
    plugin = load_task("gym")
    return plugin, resolve_env_config(plugin, {"id": gym_envs.ID, "knobs": KNOBS, **overrides})


def _env(num_envs: int = 3, stages=None, seed: int = 0, **overrides):
    plugin, config = _config(**overrides)
    stages = stages or [{"name": "only"}]
    curriculum = build_curriculum(plugin, {"stages": stages}, config)
    env = plugin.make_env(num_envs, curriculum.stages[0].params, config, seed)
    return env, curriculum


def test_each_knob_reaches_the_env_its_declared_way_at_the_next_episode_start():
    stages = [
        {"name": "a", "params": {"scale": 2.0, "offset": 0.5, "level": 3.0, "gravity_z": -9.8}},
        {"name": "b", "params": {"scale": 4.0, "offset": 1.5, "level": 7.0}},
    ]
    env, curriculum = _env(stages=stages)
    try:
        obs = env.reset()
        np.testing.assert_allclose(
            obs[:, [SCALE, OFFSET, LEVEL, GRAVITY_Z]], [[2, 0.5, 3, -9.8]] * 3
        )
        built = [sub.env for sub in env.vector.envs]
        env.set_params(curriculum.stages[1].params)
        obs = env.step(np.zeros((3, 2), np.float32)).observation
        assert (obs[:, SCALE] == 2.0).all(), "a stage change must wait for the episode start"
        obs = env.reset(np.array([True, False, False]))
        np.testing.assert_allclose(obs[0, [SCALE, OFFSET, LEVEL]], [4, 1.5, 7])
        np.testing.assert_allclose(obs[1:, [SCALE, OFFSET, LEVEL]], [[2, 0.5, 3]] * 2)
        # a changed keyword rebuilds that env only; an unchanged one keeps its env object
        assert env.vector.envs[0].env is not built[0] and env.vector.envs[1].env is built[1]
        env.reset(np.array([False, True, False]))
        env.set_params(curriculum.stages[1].params)
        env.reset(np.array([False, True, False]))
        assert env.vector.envs[1].env is not built[1]
    finally:
        env.close()


def test_actions_map_onto_the_box_bounds_and_are_clipped():
    env, _ = _env(num_envs=2)
    try:
        env.reset()
        obs = env.step(np.array([[-1.0, 1.0], [0.0, 5.0]], np.float32)).observation
        np.testing.assert_allclose(obs[:, [ACT0, ACT1]], [[0.0, 2.0], [5.0, 2.0]])
    finally:
        env.close()


def test_terminal_observation_is_kept_until_reset_and_stats_count_the_episode_once():
    env, _ = _env(num_envs=2, kwargs={"episode_steps": 2})
    try:
        env.reset()
        zero = np.zeros((2, 2), np.float32)
        env.step(zero)
        end = env.step(zero)
        assert end.terminated.all() and not end.truncated.any()
        np.testing.assert_array_equal(end.episode["episode_length"], [2, 2])
        after = env.step(zero)
        np.testing.assert_array_equal(after.observation, end.observation)
        np.testing.assert_array_equal(after.reward, [0, 0])
        assert after.terminated.all()
        np.testing.assert_array_equal(after.episode["episode_return"], [2, 2])
        assert (env.reset(np.array([True, False]))[0, STEP] == 0) and env.obs[1, STEP] == 2
    finally:
        env.close()


@pytest.mark.parametrize(
    ("metric", "expected"),
    [
        ({"key": "score", "reduce": "last"}, 5.0),
        ({"key": "score", "reduce": "mean"}, 3.0),
        ({"key": "score", "reduce": "sum"}, 15.0),
        ({"key": "score", "reduce": "max"}, 5.0),
        ({"key": "score", "reduce": "min"}, 1.0),
        ({"key": "score", "reduce": "mean", "above": 2.5}, 1.0),
        ({"key": "score", "reduce": "mean", "below": 2.5}, 0.0),
        ({"key": "is_success"}, 1.0),
        ({"source": "survived"}, 0.0),
    ],
)
def test_episode_metrics_reduce_info_keys(metric, expected):
    env, _ = _env(num_envs=2, success={"key": "is_success"}, metrics={"m": metric})
    try:
        env.reset()
        for _ in range(5):
            result = env.step(np.zeros((2, 2), np.float32))
        assert result.terminated.all()
        np.testing.assert_allclose(result.episode["m"], [expected, expected])
        np.testing.assert_allclose(result.episode["success"], [1.0, 1.0])
        assert env.metric_names == ("success", "m")
    finally:
        env.close()


def test_survived_counts_episodes_that_reach_the_step_limit():
    env, _ = _env(num_envs=1, kwargs={"episode_steps": 10}, max_episode_steps=4)
    try:
        env.reset()
        for _ in range(4):
            result = env.step(np.zeros((1, 2), np.float32))
        assert result.truncated.all() and not result.terminated.any()
        assert result.episode["success"][0] == 1.0 and env.max_episode_steps == 4
    finally:
        env.close()


def test_an_info_key_the_env_never_reports_is_a_clear_error():
    env, _ = _env(num_envs=1, success={"key": "solved"})
    try:
        env.reset()
        with pytest.raises(ValueError, match="info key 'solved'.*source: survived"):
            for _ in range(5):
                env.step(np.zeros((1, 2), np.float32))
    finally:
        env.close()


def test_non_finite_observations_end_the_episode_as_unstable():
    # is_success comes only at an episode's last regular step: an unstable end need not have it
    env, _ = _env(num_envs=2, kwargs={"nan_at": 2}, success={"key": "is_success"})
    try:
        env.reset()
        env.step(np.zeros((2, 2), np.float32))
        result = env.step(np.zeros((2, 2), np.float32))
        assert result.terminated.all() and np.isfinite(result.observation).all()
        np.testing.assert_array_equal(result.episode["unstable"], [1, 1])
        np.testing.assert_array_equal(result.episode["success"], [0, 0])
    finally:
        env.close()


def _rollout(env: GymBatchedEnv, seed: int, steps: int = 12) -> list[np.ndarray]:
    env.seed(seed)
    out = [env.reset()]
    for _ in range(steps):
        result = env.step(np.zeros((env.num_envs, env.action_size), np.float32))
        done = result.terminated | result.truncated
        out.append(result.observation)
        if done.any():
            out.append(env.reset(done))
    return out


def test_seeding_is_deterministic_also_across_rebuilds():
    stages = [{"name": "a", "params": {"scale": 2.0}}, {"name": "b", "params": {"scale": 3.0}}]
    runs = []
    for _ in range(2):
        env, curriculum = _env(stages=stages)
        try:
            first = _rollout(env, 5)
            env.set_params(curriculum.stages[1].params)  # rebuilt envs draw their own seeds
            runs.append(first + _rollout(env, 6))
        finally:
            env.close()
    for x, y in zip(*runs, strict=True):
        np.testing.assert_array_equal(x, y)
    draws = runs[0][0][:, DRAW]
    assert len(set(draws.tolist())) == 3, "each env gets its own seed"


def test_async_vectorization_steps_the_same_as_sync():
    plugin = load_task("gym")
    knobs = {"reset_noise_scale": {"via": "kwarg", "default": 0.05}}
    results = []
    for vectorization in ("sync", "async"):
        config = resolve_env_config(plugin, {"knobs": knobs, "vectorization": vectorization})
        env = plugin.make_env(2, plugin.base_params(config), config, 3)
        try:
            results.append(_rollout(env, 3, steps=8))
        finally:
            env.close()
    for x, y in zip(*results, strict=True):
        np.testing.assert_array_equal(x, y)


def test_params_follow_the_declared_knobs_and_pickle_for_worker_processes():
    plugin, config = _config()
    base = plugin.base_params(config)
    assert base.knob_values() == {"scale": 1.0, "offset": 0.0, "level": 0.0, "gravity_z": None}
    again = pickle.loads(pickle.dumps(base))
    assert again == base and type(again) is type(base)
    with pytest.raises(ConfigError, match=r"unknown GymParams field\(s\) \['sacle'\]"):
        build_curriculum(plugin, {"stages": [{"name": "a", "params": {"sacle": 2}}]}, config)


def test_the_schedule_curriculum_makes_one_stage_per_value():
    plugin, config = _config()
    params = {"knobs": {"scale": [1, 2, 3], "level": [0.0, 0.5, 1.0]}, "threshold": 0.7}
    stages = build_curriculum(plugin, {"name": "schedule", "params": params}, config).stages
    assert [s.params.scale for s in stages] == [1, 2, 3]
    assert [s.params.level for s in stages] == [0.0, 0.5, 1.0]
    assert stages[0].criterion.describe().startswith("eval/success")
    with pytest.raises(ConfigError, match="differ in length"):
        bad = {"knobs": {"scale": [1, 2], "level": [0.0]}}
        build_curriculum(plugin, {"name": "schedule", "params": bad}, config)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"knobs": {"x": {"via": "constructor"}}}, "task.env.knobs.x.via='constructor'; choices"),
        ({"vectorization": "threads"}, "task.env.vectorization='threads'; choices: sync, async"),
        ({"success": {"reduce": "median"}}, "task.env.success.reduce='median'; choices"),
        ({"metrics": {"success": {"key": "a"}}}, "reserved names"),
    ],
)
def test_bad_task_configs_are_refused_before_any_env_is_built(override, message):
    plugin = load_task("gym")
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        resolve_env_config(plugin, override)


def test_cli_refuses_a_bad_knob_in_one_line_without_creating_a_run(tmp_path: Path):
    run = tmp_path / "run"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "curriculum_rl.cli",
            "task=gym",
            "+task.env.knobs.noise={via: kwargs}",
            f"run_dir={run}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode != 0
    assert "task.env.knobs.noise.via='kwargs'; choices: kwarg, reset, attribute" in proc.stderr
    assert "Traceback" not in proc.stderr and not run.exists()


def test_schedule_without_knobs_names_what_is_missing():
    plugin, config = _config()
    with pytest.raises(ConfigError, match="needs curriculum.params.knobs"):
        build_curriculum(plugin, {"name": "schedule"}, config)


def test_task_help_lists_the_declared_knobs():
    from curriculum_rl.help import task_help

    text = task_help("gym")
    assert "schedule" in text and "knobs" in text and "base_params" not in text
