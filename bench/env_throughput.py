"""Env throughput against the raw physics ceiling, side by side, for MuJoCo ``BatchedEnv`` tasks.

For each task and physics-thread count this measures, interleaving repetitions so that load
from other processes hits both alike:

* **env steps/s**: ``env.step`` with uniform random actions in [-1, 1], done envs reset right
  away (reset time included);
* **raw/fs**: ``mj_step(m, d, frame_skip)`` on the env's own models and data with the same
  control statistics (random actions through the env's muscle map), restoring each env's reset
  state every mean-episode-length control steps (measured in the env run) so the contact regime
  matches; reported as control steps/s, i.e. raw ``mj_step``/s divided by the frame skip;
* their **ratio** (target >= 0.9), from many short alternating env/raw segments so that load
  from other processes hits both alike, and the mean random-action episode length next to the
  reference implementation's (MyoSuite's, where known).

With ``--gym`` it measures instead each task's gymnasium view, one env as other libraries step
it: ``gymnasium.make(id)`` (with the wrappers ``make`` adds) stepped with uniform random actions
in [-1, 1] and reset at each episode end (reset time included), against ``mj_step(m, d,
frame_skip)`` on a copy of that env's own model and data, in the same alternating segments.

Add a task by adding a :class:`BenchTask` to :data:`TASKS`. Usage::

    python bench/env_throughput.py                # all tasks, 16 and 64 envs, 1 and 2 threads
    python bench/env_throughput.py --tasks baoding_p1 --num-envs 8 --threads 1 --rounds 10
    python bench/env_throughput.py --tasks hand_pose hand_reach
    python bench/env_throughput.py --gym          # every task's gymnasium id, one env
    python bench/env_throughput.py --gym --tasks baoding_p1 pen --rounds 10
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from curriculum_rl.envs.mujoco_batch import ThreadPool, muscle_ctrl


@dataclass(frozen=True)
class BenchTask:
    """A task to benchmark.

    Attributes:
        make_env: ``make_env(num_envs, physics_threads) -> env``; the env must expose ``sim``
            (a ``MujocoBatch``), ``frame_skip``, ``action_size`` and ``config.action_mapping``.
        reference_episode_length: mean random-action episode length of the reference
            implementation (``None`` if unknown).
        reference_label: where that number comes from.
        make_reference_env: optional env factory with the reference's episode-ending settings,
            for the episode-length comparison when ``make_env`` differs from them.
        gym_id: the task's gymnasium id as ``gymnasium.make`` takes it (``module:id`` imports
            the task package, which registers it), for ``--gym``.
    """

    make_env: Callable[[int, int], Any]
    reference_episode_length: float | None = None
    reference_label: str = ""
    make_reference_env: Callable[[int, int], Any] | None = None
    gym_id: str = ""


def _baoding(drop_threshold: float | None = None) -> Callable[[int, int], Any]:
    def make(num_envs: int, threads: int) -> Any:
        from curriculum_rl_tasks.baoding.env import BaodingEnv
        from curriculum_rl_tasks.baoding.params import PHASE_1, BaodingEnvConfig

        params = PHASE_1
        if drop_threshold is not None:
            params = dataclasses.replace(params, drop_threshold=drop_threshold)
        return BaodingEnv(num_envs, params, BaodingEnvConfig(physics_threads=threads), seed=0)

    return make


def _hand_pose(num_envs: int, threads: int) -> Any:
    from curriculum_rl_tasks.hand_pose.env import HandPoseEnv
    from curriculum_rl_tasks.hand_pose.params import MYOSUITE, HandPoseEnvConfig

    return HandPoseEnv(num_envs, MYOSUITE, HandPoseEnvConfig(physics_threads=threads), seed=0)


def _hand_reach(num_envs: int, threads: int) -> Any:
    from curriculum_rl_tasks.hand_reach.env import HandReachEnv
    from curriculum_rl_tasks.hand_reach.params import MYOSUITE, HandReachEnvConfig

    return HandReachEnv(num_envs, MYOSUITE, HandReachEnvConfig(physics_threads=threads), seed=0)


def _reorient(params: str = "PAPER") -> Callable[[int, int], Any]:
    def make(num_envs: int, threads: int) -> Any:
        from curriculum_rl_tasks.reorient import params as rp
        from curriculum_rl_tasks.reorient.env import ReorientEnv

        config = rp.ReorientEnvConfig(physics_threads=threads)
        return ReorientEnv(num_envs, getattr(rp, params), config, seed=0)

    return make


def _pen(params: str = "PAPER", episode_steps: int = 100) -> Callable[[int, int], Any]:
    def make(num_envs: int, threads: int) -> Any:
        from curriculum_rl_tasks.pen import params as pp
        from curriculum_rl_tasks.pen.env import PenEnv

        config = pp.PenEnvConfig(physics_threads=threads, episode_steps=episode_steps)
        return PenEnv(num_envs, getattr(pp, params), config, seed=0)

    return make


TASKS: dict[str, BenchTask] = {
    "baoding_p1": BenchTask(
        make_env=_baoding(),
        reference_episode_length=17.7,
        reference_label="MyoSuite myoChallengeBaodingP1-v1 (drop 1.25 m)",
        make_reference_env=_baoding(drop_threshold=1.25),
        gym_id="curriculum_rl_tasks.baoding:curriculum_rl/BaodingP1-v0",
    ),
    "hand_pose": BenchTask(
        make_env=_hand_pose,
        reference_episode_length=100.0,
        reference_label="MyoSuite myoHandPoseRandom-v0",
        gym_id="curriculum_rl_tasks.hand_pose:curriculum_rl/HandPose-v0",
    ),
    "hand_reach": BenchTask(
        make_env=_hand_reach,
        reference_episode_length=100.0,
        reference_label="MyoSuite myoHandReachRandom-v0",
        gym_id="curriculum_rl_tasks.hand_reach:curriculum_rl/HandReach-v0",
    ),
    "reorient": BenchTask(
        make_env=_reorient(),
        reference_episode_length=31.0,
        reference_label="MyoSuite myoChallengeDieReorientP1-v0",
        make_reference_env=_reorient("MYOSUITE_P1"),
        gym_id="curriculum_rl_tasks.reorient:curriculum_rl/Reorient-v0",
    ),
    "pen": BenchTask(
        make_env=_pen(),
        reference_episode_length=20.9,
        reference_label="MyoSuite myoHandPenTwirlRandom-v0 (50-step horizon)",
        make_reference_env=_pen("MYOSUITE", 50),
        gym_id="curriculum_rl_tasks.pen:curriculum_rl/Pen-v0",
    ),
}


class EnvRunner:
    """Steps an env with uniform random actions, resetting done envs at once."""

    def __init__(self, env: Any, rng: np.random.Generator) -> None:
        self.env, self.rng = env, rng
        self.lengths: list[float] = []
        env.reset()

    def run(self, steps: int) -> float:
        """Run ``steps`` batch steps; return the seconds spent (resets included)."""
        env = self.env
        actions = self.rng.uniform(-1.0, 1.0, (steps, env.num_envs, env.action_size))
        start = time.perf_counter()
        for k in range(steps):
            result = env.step(actions[k])
            done = result.terminated | result.truncated
            if done.any():
                self.lengths.extend(result.episode["episode_length"][done].tolist())
                env.reset(done)
        return time.perf_counter() - start


class GymRunner:
    """Steps one gymnasium env with uniform random actions, resetting it at each episode end."""

    def __init__(self, env: Any, rng: np.random.Generator) -> None:
        self.env, self.rng = env, rng
        self.lengths: list[float] = []
        env.reset(seed=0)

    def run(self, steps: int) -> float:
        """Run ``steps`` env steps; return the seconds spent (resets included)."""
        env = self.env
        space = env.action_space
        actions = self.rng.uniform(-1.0, 1.0, (steps, *space.shape)).astype(space.dtype)
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                self.lengths.append(info["episode"]["l"])
                env.reset()
        return time.perf_counter() - start


class RawRunner:
    """``mj_step(m, d, frame_skip)`` on an env's models and data, as the env would step them.

    Controls are the env's muscle map of uniform random actions; every ``period`` control steps
    all envs go back to a reset state of the env. The runner steps its own copies of the data,
    so the env's episodes are not disturbed between segments.
    """

    def __init__(self, env: Any, pool: ThreadPool, period: int, rng: np.random.Generator) -> None:
        self.env, self.pool, self.period, self.rng = env, pool, max(1, period), rng
        env.reset()
        self.saved, self.datas = [], []
        for m, d in zip(env.sim.models, env.sim.datas, strict=True):
            for out in (self.saved, self.datas):
                copy = mujoco.MjData(m)
                mujoco.mj_copyData(copy, m, d)
                out.append(copy)
        self.count = 0
        self.ctrl = np.zeros((env.num_envs, env.action_size))

    def _one(self, i: int) -> None:
        m, d = self.env.sim.models[i], self.datas[i]
        if self.count % self.period == 0:
            mujoco.mj_copyData(d, m, self.saved[i])
        d.ctrl[:] = self.ctrl[i]
        mujoco.mj_step(m, d, self.env.frame_skip)

    def run(self, steps: int) -> float:
        """Run ``steps`` control steps of all envs; return the seconds spent."""
        env = self.env
        ctrl = muscle_ctrl(
            self.rng.uniform(-1.0, 1.0, (steps, env.num_envs, env.action_size)),
            env.config.action_mapping,
        )
        indices = list(range(env.num_envs))
        start = time.perf_counter()
        for k in range(steps):
            self.ctrl = ctrl[k]
            self.pool.map(self._one, indices)
            self.count += 1
        return time.perf_counter() - start


def mean_episode_length(make: Callable[[int, int], Any], num_envs: int, episodes: int) -> float:
    """Mean random-action episode length of ``episodes`` episodes."""
    env = make(num_envs, 1)
    runner = EnvRunner(env, np.random.default_rng(1))
    while len(runner.lengths) < episodes:
        runner.run(50)
    env.close()
    return float(np.mean(runner.lengths[:episodes]))


def bench_task(name: str, task: BenchTask, n: int, args: argparse.Namespace) -> None:
    seg = args.segment
    rounds = max(8, round(args.rounds * 16 / n))  # about the same env steps at any env count
    print(f"\n== {name}: {n} envs, {rounds} rounds of {seg} env steps + {seg} raw steps")
    print(f"{'threads':>7} {'env steps/s':>12} {'raw/fs':>10} {'ratio':>6} {'raw mj_step/s':>14}")
    lengths: list[float] = []
    for threads in args.threads:
        env = task.make_env(n, threads)
        pool = ThreadPool(min(threads, n))
        rng = np.random.default_rng(0)
        runner = EnvRunner(env, rng)
        runner.run(100)  # warm-up, and the episode length the raw runner resets with
        raw = RawRunner(env, pool, round(float(np.mean(runner.lengths))), rng)
        runner = EnvRunner(env, rng)
        raw.run(10)
        # Short alternating segments, so load from other processes hits both alike.
        t_env = t_raw = 0.0
        ratios = []
        for _ in range(rounds):
            te, tr = runner.run(seg), raw.run(seg)
            t_env, t_raw = t_env + te, t_raw + tr
            ratios.append(tr / te)
        lengths.extend(runner.lengths)
        env.close()
        pool.close()
        e, r = n * seg * rounds / t_env, n * seg * rounds / t_raw
        q1, q3 = np.percentile(ratios, [25, 75])
        print(f"{threads:>7} {e:>12.0f} {r:>10.0f} {e / r:>6.2f} {r * env.frame_skip:>14.0f}")
        print(f"{'':>7} per-round ratio quartiles {q1:.2f}-{q3:.2f}")
    print(f"mean random-action episode length ({len(lengths)} episodes): {np.mean(lengths):.2f}")
    if task.reference_episode_length is not None and n == args.num_envs[0]:
        ours = float(np.mean(lengths))
        if task.make_reference_env is not None:
            ours = mean_episode_length(task.make_reference_env, n, args.ref_episodes)
        print(
            f"  with the reference's settings: {ours:.2f} vs {task.reference_episode_length} "
            f"({task.reference_label})"
        )


def bench_gym(name: str, task: BenchTask, args: argparse.Namespace) -> None:
    """``--gym``: the task's gymnasium id, one env, against the raw physics of its own model."""
    import gymnasium as gym

    seg = args.segment
    rounds = max(8, args.rounds * 16)  # as many env steps as the batched runs' at 16 envs
    env = gym.make(task.gym_id)
    batched = env.unwrapped.batched  # the one-env BatchedEnv behind it: its model and data
    print(f"\n== {name}: gymnasium.make({task.gym_id.split(':')[-1]!r}), one env")
    print(f"   {rounds} rounds of {seg} env steps + {seg} raw steps")
    rng = np.random.default_rng(0)
    runner = GymRunner(env, rng)
    for _ in range(20):  # warm-up, and the episode length the raw runner resets with
        runner.run(100)
        if len(runner.lengths) >= 5:
            break
    period = round(float(np.mean(runner.lengths))) if runner.lengths else batched.max_episode_steps
    pool = ThreadPool(1)
    raw = RawRunner(batched, pool, period, rng)  # copies the data after a reset of it
    runner = GymRunner(env, rng)
    raw.run(10)
    t_env = t_raw = 0.0
    ratios = []
    for _ in range(rounds):  # short alternating segments: load hits both alike
        te, tr = runner.run(seg), raw.run(seg)
        t_env, t_raw = t_env + te, t_raw + tr
        ratios.append(tr / te)
    env.close()
    pool.close()
    e, r = seg * rounds / t_env, seg * rounds / t_raw
    q1, q3 = np.percentile(ratios, [25, 75])
    print(f"{'env steps/s':>12} {'raw/fs':>10} {'ratio':>6} {'raw mj_step/s':>14}")
    print(f"{e:>12.0f} {r:>10.0f} {e / r:>6.2f} {r * batched.frame_skip:>14.0f}")
    print(f"per-round ratio quartiles {q1:.2f}-{q3:.2f}; raw state restored every {period} steps")
    print(f"env time per step beyond the raw physics: {1e6 * (1.0 / e - 1.0 / r):.0f} us")
    lengths = runner.lengths
    print(f"mean random-action episode length ({len(lengths)} episodes): {np.mean(lengths):.2f}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), choices=list(TASKS))
    parser.add_argument(
        "--num-envs",
        type=int,
        nargs="+",
        default=[16, 64],
        help="envs per batch: 16 (the reference PPO settings) and 64 (algo=throughput)",
    )
    parser.add_argument("--segment", type=int, default=20, help="steps per env/raw segment")
    parser.add_argument(
        "--rounds",
        type=int,
        default=30,
        help="env/raw segment pairs at 16 envs (scaled by 16 / envs, at least 8)",
    )
    parser.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--ref-episodes", type=int, default=300)
    parser.add_argument(
        "--gym",
        action="store_true",
        help="each task's gymnasium id (gymnasium.make, one env) instead of the batched env",
    )
    args = parser.parse_args(argv)
    # MuJoCo appends warnings to MUJOCO_LOG.TXT in the working directory: keep it out of the repo.
    os.chdir(tempfile.mkdtemp(prefix="env_throughput_"))
    print(f"python {sys.version.split()[0]}, mujoco {mujoco.__version__}, {os.cpu_count()} CPUs")
    start = time.perf_counter()
    if args.gym:
        for name in args.tasks:
            bench_gym(name, TASKS[name], args)
    for n in [] if args.gym else args.num_envs:
        for name in args.tasks:
            bench_task(name, TASKS[name], n, args)
    print(f"\ntotal {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
