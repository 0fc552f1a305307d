"""The one-env fast paths give what the general paths give, bit for bit.

* A one-env MyoHand batch addresses its env by index in ``step`` (``HandTaskEnv._all_rows == 0``:
  numpy scalars and 1-D rows) instead of by ``slice(None)`` as a batch does; Baoding, pen and
  reorient then compute observation and reward on Python floats (``_advance_one`` and the
  object tasks' ``*_one`` hooks).
* ``GymTaskEnv`` steps such a batch in place (``InPlaceStepEnv``), without a ``StepResult``.

Compared: observations, rewards, flags, every episode statistic, the recordable step and
episode quantities, resets (all envs and by mask), a frozen done env stepped again, and an
instability.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from curriculum_rl import list_tasks, load_task
from curriculum_rl.run_objects import build_curriculum, resolve_env_config
from curriculum_rl_tasks.myohand.hand_env import HandEnvConfig

HAND_TASKS = [t for t in list_tasks() if issubclass(load_task(t).env_config_type, HandEnvConfig)]


def _one_env(task: str, **config: object) -> object:
    plugin = load_task(task)
    stage = build_curriculum(plugin, {"name": "default"}).stages[-1]
    return plugin.make_env(1, stage.params, resolve_env_config(plugin, config), 0)


def _rollout(env: object, steps: int = 60, blow_up_at: int = 23) -> list[np.ndarray]:
    env.seed(5)
    rng = np.random.default_rng(5)
    out = [env.reset()]
    for k in range(steps):
        if k == blow_up_at:
            env.sim.datas[0].qvel[0] = np.nan
        result = env.step(rng.uniform(-1.2, 1.2, (1, env.action_size)).astype(np.float32))
        out += [result.observation, result.reward, result.terminated, result.truncated]
        out += [np.asarray(result.episode[key]) for key in sorted(result.episode)]
        out += [np.asarray(v) for v in env.step_record().values()]
        out += [np.asarray(v) for v in env.episode_record().values()]
        done = result.terminated | result.truncated
        if done.any() and k % 3:  # else the done env is stepped once more, frozen
            out.append(env.reset(done if k % 2 else None))
    return out


def _assert_same(first: list[np.ndarray], second: list[np.ndarray]) -> None:
    assert len(first) == len(second)
    for k, (a, b) in enumerate(zip(first, second, strict=True)):
        assert a.dtype == b.dtype and a.shape == b.shape, k
        assert a.tobytes() == b.tobytes(), k  # bit for bit, signed zeros and NaNs included


@pytest.mark.parametrize("observation", ["joints", "proprio"])
@pytest.mark.parametrize("task", HAND_TASKS)
def test_one_env_indexed_step_matches_the_sliced_one(task: str, observation: str) -> None:
    env = _one_env(task, observation=observation)
    try:
        assert env._all_rows == 0
        indexed = _rollout(env)
        env._all_rows = slice(None)
        _assert_same(indexed, _rollout(env))
    finally:
        env.close()


GYM_IDS = {
    "baoding": "curriculum_rl/BaodingP1-v0",
    "hand_pose": "curriculum_rl/HandPose-v0",
    "hand_reach": "curriculum_rl/HandReach-v0",
    "reorient": "curriculum_rl/Reorient-v0",
    "pen": "curriculum_rl/Pen-v0",
}


def _gym_rollout(env: gym.Env, steps: int = 150) -> list[np.ndarray]:
    obs, _ = env.reset(seed=2)
    out = [obs]
    rng = np.random.default_rng(2)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(
            rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        )
        assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
        out += [obs, np.array([reward, terminated, truncated])]
        if terminated or truncated:
            stats = {k: v for k, v in info["episode"].items() if k != "t"}
            out.append(np.array([stats[k] for k in sorted(stats)]))
            out.append(np.array(sorted(stats)))
            out.append(env.reset()[0])
        else:
            assert info == {}
    return out


@pytest.mark.parametrize("task", sorted(GYM_IDS))
def test_gym_view_steps_in_place_as_through_the_step_result(task: str) -> None:
    env_id = f"curriculum_rl_tasks.{task}:{GYM_IDS[task]}"
    in_place, general = gym.make(env_id), gym.make(env_id)
    try:
        assert in_place.unwrapped._in_place
        general.unwrapped._in_place = False
        _assert_same(_gym_rollout(in_place), _gym_rollout(general))
    finally:
        in_place.close()
        general.close()


def test_row_operations_give_one_env_the_numbers_of_a_batch_row() -> None:
    from curriculum_rl.envs import rowops

    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 4, 9))
    rots = rng.normal(size=(4, 3, 3))
    pairs = rng.normal(size=(4, 2, 3))
    for i in range(4):  # a row alone (the one-env path) and within its batch, bit for bit
        assert rowops.row_dot(a[i], b[i]) == rowops.row_dot(a, b)[i]
        assert rowops.row_norm(a[i]) == rowops.row_norm(a)[i]
        one = rowops.rotate_rows_each(pairs[i], rots[i])
        assert one.tobytes() == rowops.rotate_rows_each(pairs, rots)[i].tobytes()
        columns = (a[:, 0], a[:, 1] > 0, -b[:, 2])
        stacked = rowops.column_stack(*(c[i] for c in columns))
        assert stacked.dtype == np.float64 and stacked.shape == (3,)
        assert stacked.tobytes() == rowops.column_stack(*columns)[i].tobytes()
    assert rowops.any_true(np.array([False, True])) and not rowops.any_true(np.zeros(3, bool))
    assert rowops.any_true(np.True_) and not rowops.any_true(np.False_)
