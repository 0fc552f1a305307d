"""Helpers shared by the MyoHand task tests: env fixtures, rollouts and the checks every hand task
makes the same way (its task-specific numbers stay in its own tests).

What ``tests/tasks/test_contract.py`` already checks for every registered task -- protocol
membership, shapes and dtypes of observations, rewards and flags, finite values, a step reporting
exactly the episode statistics ``episode_keys`` names, same seed -> same rollout, other seed ->
other rollout, ``seed()`` as good as a new env, params applied at episode starts only (masked
resets included), every curriculum stage and variant builds an env -- is not repeated here.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from curriculum_rl.envs.batched import RecordableEnv, StepResult, episode_keys
from curriculum_rl_tasks.myohand import hand_spec, object_scene
from tests.helpers import add_test_plugin

MakeEnv = Callable[..., Any]


def random_actions(n: int, seed: int = 0) -> Iterator[np.ndarray]:
    """Endless ``[n, 39]`` uniform actions in [-1, 1]."""
    rng = np.random.default_rng(seed)
    while True:
        yield rng.uniform(-1.0, 1.0, (n, 39))


def env_fixture(env_type: type, config_type: type, default_params: Any) -> Any:
    """A ``make_env`` fixture: ``make_env(n=2, params=default_params, seed=0, **config)``
    builds an ``env_type`` with ``config_type(**config)`` and closes it after the test."""

    @pytest.fixture
    def make_env() -> Iterator[MakeEnv]:
        envs = []

        def make(n: int = 2, params: Any = default_params, seed: int = 0, **config: Any) -> Any:
            env = env_type(n, params, config_type(**config), seed=seed)
            envs.append(env)
            return env

        yield make
        for env in envs:
            env.close()

    return make_env


def gymnasium_step(env_id: str, observation_size: int, **kwargs: Any) -> Any:
    """``gym.make(env_id, **kwargs)`` resets (seed 0) to ``observation_size`` observations with
    39 actions and takes a finite zero-action step; returns its batched env (closed)."""
    env = gym.make(env_id, **kwargs)
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (observation_size,) and env.action_space.shape == (39,)
        obs, reward, *_ = env.step(np.zeros(39, np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward)
        return env.unwrapped.batched
    finally:
        env.close()


def plugin_fixture(name: str) -> Any:
    """A ``registered`` fixture: task ``name`` resolvable by ``load_task`` (its entry point)."""

    @pytest.fixture
    def registered(monkeypatch: pytest.MonkeyPatch) -> str:
        add_test_plugin(monkeypatch, name, f"curriculum_rl_tasks.{name}.plugin:PLUGIN")
        return name

    return registered


def rollout(env: Any, steps: int = 25, seed: int = 7) -> np.ndarray:
    """The observations of a random-action rollout from ``reset``, done envs reset at once."""
    out = [env.reset()]
    actions = random_actions(env.num_envs, seed=seed)
    for _ in range(steps):
        r = env.step(next(actions))
        out.append(r.observation)
        done = r.terminated | r.truncated
        if done.any():
            out.append(env.reset(done))
    return np.stack(out)


def check_protocol(
    make_env: MakeEnv,
    observation_size: int,
    episode_steps: int,
    dt: float,
    task_stats: tuple[str, ...],
) -> Any:
    """A 3-env batch is a ``RecordableEnv`` with these sizes (39 muscles) and control step,
    whose episode statistics are the common ones, then ``task_stats``; returns the env.
    (Membership of ``BatchedEnv``, the shapes and dtypes of observations, rewards and flags, and
    a step reporting exactly these statistics: ``tests/tasks/test_contract.py``.)"""
    env = make_env(3)
    assert isinstance(env, RecordableEnv)
    assert (env.observation_size, env.action_size, env.max_episode_steps) == (
        observation_size, 39, episode_steps,
    )  # fmt: skip
    assert env.dt == pytest.approx(dt)
    assert episode_keys(env) == (
        "episode_return", "episode_length", "unstable", "solved_fraction", *task_stats,
    )  # fmt: skip
    return env


def check_observation_rows(
    env: Any, check: Callable[[Any, np.ndarray, int], None], steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """``check(env, obs, i)`` for every env of ``env`` after ``reset`` and again after ``steps``
    random-action steps; returns both observations."""
    first = env.reset()
    for i in range(env.num_envs):
        check(env, first, i)
    actions = random_actions(env.num_envs)
    obs = first
    for _ in range(steps):
        obs = env.step(next(actions)).observation
    for i in range(env.num_envs):
        check(env, obs, i)
    return first, obs


def proprio_observation(make_env: MakeEnv, *params: Any) -> tuple[Any, np.ndarray]:
    """A 2-env batch with the ``proprio`` observation (``params`` as ``make_env`` takes them)
    and its observation after 3 random-action steps from reset."""
    env = make_env(2, *params, observation="proprio")
    env.reset()
    actions = random_actions(2)
    for _ in range(3):
        obs = env.step(next(actions)).observation
    return env, obs


def steps_until_an_end(
    env: Any, steps: int, actions: Callable[[np.ndarray], np.ndarray] | None = None
) -> Iterator[tuple[np.ndarray, StepResult]]:
    """``(previous observation, result)`` of up to ``steps`` random-action steps from reset
    (``actions`` maps the uniform draws), until the first step that ends an episode."""
    prev = env.reset()
    draws = random_actions(env.num_envs)
    for _ in range(steps):
        a = next(draws)
        r = env.step(a if actions is None else actions(a))
        yield prev, r
        if (r.terminated | r.truncated).any():
            return
        prev = r.observation


def recorded_step(env: Any) -> tuple[StepResult, dict[str, np.ndarray]]:
    """One random-action step of ``env`` from reset and its ``step_record``."""
    env.reset()
    r = env.step(next(random_actions(env.num_envs)))
    return r, env.step_record()


def check_recorded_reward(
    rec: dict[str, np.ndarray],
    terms: tuple[str, ...],
    weights: Any,
    reward: np.ndarray,
    abs: float = 1e-5,  # noqa: A002
) -> None:
    """The recorded reward terms (``reward/<term>``), weighted, sum to each env's reward."""
    recorded = np.stack([rec[f"reward/{t}"] for t in terms], 1)
    assert recorded @ np.asarray(weights, dtype=np.float64) == pytest.approx(reward, abs=abs)


def block_norms(obs: np.ndarray, layout: dict[str, slice], block: str) -> np.ndarray:
    """The norm of each env's ``block`` of the observations ``obs``."""
    return np.linalg.norm(obs[:, layout[block]].astype(np.float64), axis=1)


def check_free_hand_episode_stats(
    env: Any, layout: dict[str, slice], error: str, threshold: float, stat: str
) -> StepResult:
    """Random-action episodes of an object-free hand task until every env ended once: at each
    end ``solved_fraction`` is the steps whose ``error`` norm was below ``threshold`` over the
    whole horizon, ``stat`` the last error norm and ``effort`` the mean ``||act|| / 39``; returns
    the last step's result."""
    n, horizon = env.num_envs, env.max_episode_steps
    env.reset()
    actions = random_actions(n)
    solved, effort = np.zeros(n), np.zeros(n)
    ended = np.zeros(n, dtype=bool)
    while not ended.all():
        r = env.step(next(actions))
        running = ~ended
        e = block_norms(r.observation, layout, error)
        solved[running] += e[running] < threshold
        effort[running] += block_norms(r.observation[running], layout, "act") / 39
        done = (r.terminated | r.truncated) & running
        for i in np.flatnonzero(done):
            length = r.episode["episode_length"][i]
            assert r.episode["solved_fraction"][i] == pytest.approx(solved[i] / horizon)
            assert r.episode[stat][i] == pytest.approx(e[i], rel=1e-5)
            assert r.episode["effort"][i] == pytest.approx(effort[i] / length, rel=1e-5)
        ended |= done
    return r


def check_seeding_beyond_the_contract(make_env: MakeEnv, params: Any, n: int) -> None:
    """Rollouts with ``params`` do not depend on the physics thread count, and ``seed()``
    re-seeds an env as if it had been built with that seed (the contract checks that with the
    final task's params; ``params`` here draw more of a task's random choices)."""
    a = rollout(make_env(n, params, seed=3))
    assert np.array_equal(a, rollout(make_env(n, params, seed=3, physics_threads=2)))
    reseeded = make_env(n, params, seed=99)
    reseeded.seed(3)
    assert np.array_equal(rollout(reseeded), a)


def check_action_mappings(
    make_env: MakeEnv, mappings: tuple[str, ...] = ("sigmoid", "linear")
) -> dict[str, np.ndarray]:
    """Each mapping's excitations reach ``ctrl`` (out-of-range actions clipped first); returns
    mapping -> the expected ``[2, 39]`` excitations."""
    a = np.linspace(-1.0, 1.0, 39)[None].repeat(2, 0)
    a[1, :3] = (-5.0, 5.0, 0.5)  # out of range: clipped
    clipped = np.clip(a, -1, 1)
    wants = {
        "sigmoid": 1.0 / (1.0 + np.exp(-5.0 * (clipped - 0.5))),
        "linear": (clipped + 1.0) / 2.0,
    }
    for mapping in mappings:
        env = make_env(2, action_mapping=mapping)
        env.reset()
        env.step(a)
        for i in range(2):
            assert env.sim.datas[i].ctrl == pytest.approx(wants[mapping][i], rel=1e-12)
    return wants


def check_muscle_state(env: Any, obs: np.ndarray, i: int) -> mujoco.MjData:
    """The ``proprio`` head of env ``i``'s observation is the exact post-step muscle state;
    returns the ``mj_forward``-ed copy of its data for further checks."""
    d = copy.copy(env.sim.datas[i])
    mujoco.mj_forward(env.sim.models[i], d)
    o = obs[i].astype(np.float64)
    layout = env.layout
    assert o[layout["muscle_length"]] == pytest.approx(d.actuator_length, rel=1e-6, abs=1e-7)
    assert o[layout["muscle_velocity"]] == pytest.approx(d.actuator_velocity, rel=1e-5, abs=1e-6)
    assert o[layout["muscle_force"]] == pytest.approx(d.actuator_force, rel=1e-5, abs=1e-4)
    return d


def check_done_envs_stay_frozen(env: Any) -> None:
    """For a 2-env ``env`` whose first step ends both episodes: stepping done envs changes
    nothing, and an env reset alone runs again while the other stays frozen."""
    env.reset()
    first = env.step(np.zeros((2, 39)))
    assert first.terminated.all() and first.episode["episode_length"] == pytest.approx([1, 1])
    again = env.step(np.ones((2, 39)))
    assert np.array_equal(again.observation, first.observation)
    assert not again.reward.any() and again.terminated.all()
    assert again.episode["episode_length"] == pytest.approx([1, 1])
    env.reset(np.array([True, False]))
    third = env.step(np.zeros((2, 39)))
    assert third.episode["episode_length"] == pytest.approx([1, 1])  # env 0 restarted
    assert np.array_equal(third.observation[1], first.observation[1])


def check_instability_ends_only_that_episode(
    make_env: MakeEnv, i: int = 0, dof: int = 0, value: float = np.nan
) -> StepResult:
    """Blowing up ``qvel[dof]`` of env ``i`` of 2 ends only its episode, unstable, with no
    reward and its last good observation; a fresh episode runs again. Returns the unstable
    step's result."""
    env = make_env(2)
    env.reset()
    before = env.step(np.zeros((2, 39))).observation
    env.sim.datas[i].qvel[dof] = value
    r = env.step(np.zeros((2, 39)))
    only = (np.arange(2) == i).tolist()
    assert r.terminated.tolist() == only
    assert r.episode["unstable"].tolist() == [float(x) for x in only]
    assert np.isfinite(r.observation).all()
    assert np.array_equal(r.observation[i], before[i])  # the last good observation
    assert r.reward[i] == 0.0
    env.reset(np.arange(2) == i)
    again = env.step(np.zeros((2, 39)))
    assert not again.terminated[i] and again.episode["unstable"][i] == 0.0
    return r


def mean_random_episode_length(env: Any, episodes: int) -> float:
    """Mean length of ``episodes`` random-action episodes (actions seeded 1234); closes ``env``."""
    rng = np.random.default_rng(1234)
    lengths: list[float] = []
    env.reset()
    while len(lengths) < episodes:
        result = env.step(rng.uniform(-1.0, 1.0, (env.num_envs, 39)))
        done = result.terminated | result.truncated
        if done.any():
            lengths.extend(result.episode["episode_length"][done].tolist())
            env.reset(done)
    env.close()
    return float(np.mean(lengths[:episodes]))


def float_fields(m: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every floating-point array of a model, by name."""
    out = {}
    for name in dir(m):
        value = getattr(m, name, None)
        if isinstance(value, np.ndarray) and value.dtype.kind == "f":
            out[name] = value
    return out


def check_matches_a_fresh_compile(changed: mujoco.MjModel, spec: mujoco.MjSpec) -> None:
    """Every floating-point array of ``changed`` (a model edited in place) equals that of
    ``spec`` compiled from scratch, and so do the statistics ``meaninertia`` and ``meanmass``."""
    fresh = hand_spec.compile_spec(spec)
    got, want = float_fields(changed), float_fields(fresh)
    assert got.keys() == want.keys()
    bad = [k for k in got if not np.allclose(got[k], want[k], rtol=1e-9, atol=1e-12)]
    assert bad == []
    assert changed.stat.meaninertia == pytest.approx(fresh.stat.meaninertia, rel=1e-12)
    assert changed.stat.meanmass == pytest.approx(fresh.stat.meanmass, rel=1e-12)


def check_back_to(changed: mujoco.MjModel, original: mujoco.MjModel) -> None:
    """Every floating-point array of ``changed`` is back to ``original``'s."""
    orig = float_fields(original)
    assert [k for k, v in float_fields(changed).items() if not np.allclose(v, orig[k])] == []


def offset_in_trapezium(scene: Any) -> np.ndarray:
    """The object's start position in the ``trapezium_r`` frame at the start pose."""
    d = mujoco.MjData(scene.model)
    d.qpos[:23] = object_scene.start_qpos()
    mujoco.mj_kinematics(scene.model, d)
    trap = scene.model.body("trapezium_r").id
    return d.xmat[trap].reshape(3, 3).T @ (scene.frame.pos - d.xpos[trap])
