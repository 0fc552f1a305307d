"""Experience collection through TorchRL collectors over batched envs.

``workers == 1``: one :class:`TorchRLBatchedEnv` of ``num_envs`` envs in the trainer process,
driven by TorchRL's ``Collector`` (physics threads inside the env use the cores).
``workers > 1``: ``MultiSyncCollector`` with one batched env of ``num_envs / workers`` envs per
worker process (one torch thread each); batches are concatenated along the env dimension.

Stage params reach every env through :meth:`ExperienceCollector.set_params` (in the workers via
the collector's remote-call channel); they apply at each env's next episode start.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector, MultiSyncCollector

from curriculum_rl.envs.batched import CONDITION, UNSTABLE, BatchedEnv
from curriculum_rl.envs.torchrl_env import TorchRLBatchedEnv


class EnvWorkerError(RuntimeError):
    """An env worker process died or raised; the message carries its cause."""


def _worker_env(
    make_batched: Callable[[int, int], BatchedEnv],
    num_envs: int,
    seed: int,
    recurrent_state: dict[str, tuple[int, ...]],
    params_version: int,
    fault_dir: Path | None = None,
    in_worker: bool = True,
) -> TorchRLBatchedEnv:
    if in_worker:  # one torch thread per worker process (2-core machines thrash otherwise)
        torch.set_num_threads(1)
    return TorchRLBatchedEnv(
        functools.partial(make_batched, num_envs, seed),
        recurrent_state,
        params_version=params_version,
        fault_dir=fault_dir,
    )


class ExperienceCollector:
    """Yields ``[num_envs, rollout_length]`` batches from the current policy.

    Args:
        make_batched: ``make_batched(num_envs, seed) -> BatchedEnv`` (picklable for workers).
        policy: the collection policy (``CollectorPolicy``).
        num_envs: envs in total.
        workers: env worker processes (1 = in process).
        rollout_length: steps per env per yielded batch.
        seed: base seed (worker ``i`` gets ``seed + 1000 * i``).
        recurrent_state: recurrent-state entries the envs zero at resets.
        params_version: version tag of the params ``make_batched`` builds envs with.
        fault_dir: where env workers write the traceback of an exception before they die.
    """

    def __init__(
        self,
        make_batched: Callable[[int, int], BatchedEnv],
        policy: Any,
        num_envs: int,
        workers: int,
        rollout_length: int,
        seed: int,
        recurrent_state: dict[str, tuple[int, ...]],
        params_version: int = 0,
        fault_dir: Path | None = None,
    ) -> None:
        self.fault_dir = fault_dir
        if workers < 1 or num_envs % workers:
            raise ValueError(
                f"collector.num_envs={num_envs} must be a positive multiple of "
                f"collector.workers={workers}"
            )
        self.workers = workers
        frames = num_envs * rollout_length
        if workers == 1:
            env = _worker_env(
                make_batched,
                num_envs,
                seed,
                recurrent_state,
                params_version,
                fault_dir,
                in_worker=False,  # the learner's own thread count stays
            )
            self._collector = Collector(
                env,
                policy,
                frames_per_batch=frames,
                total_frames=-1,
                # Same device everywhere: no per-step TensorDict copies between devices.
                device="cpu",
                track_traj_ids=False,
                trust_policy=True,
            )
            self._env = env
        else:
            per_worker = num_envs // workers
            factories = [
                functools.partial(
                    _worker_env,
                    make_batched,
                    per_worker,
                    seed + 1000 * i,
                    recurrent_state,
                    params_version,
                    fault_dir,
                )
                for i in range(workers)
            ]
            self._collector = MultiSyncCollector(
                factories,
                policy,
                frames_per_batch=frames,
                total_frames=-1,
                cat_results=0,
                device="cpu",
                trust_policy=True,
                use_buffers=True,
            )
            self._env = None
        self._iter: Iterator[TensorDictBase] | None = None

    def set_params(self, params: Any, version: int) -> None:
        """Send stage params (tagged ``version``) to every env; they apply at episode starts."""
        if self._env is not None:
            self._env.set_params(params, version)
            return
        try:
            self._collector.map_fn(
                "env.set_params", list_of_args=[(params, version)] * self.workers
            )
        except Exception as exc:
            raise EnvWorkerError(f"could not reach the env workers: {exc}") from exc

    def next_batch(self) -> TensorDictBase:
        """Collect one batch; a dead or failing env worker raises :class:`EnvWorkerError`."""
        if self._iter is None:
            self._iter = iter(self._collector)
        try:
            return next(self._iter)
        except StopIteration as exc:  # pragma: no cover - total_frames=-1 never stops
            raise RuntimeError("collector stopped unexpectedly") from exc
        except Exception as exc:
            if self._env is not None:
                raise  # in-process errors keep their own type and traceback
            raise EnvWorkerError(self._describe_failure(exc)) from exc

    def _describe_failure(self, exc: Exception) -> str:
        """The worker's own exception if it wrote one, else what the collector saw."""
        reports = sorted(self.fault_dir.glob("env_pid*.txt")) if self.fault_dir else []
        if reports:
            last_line = reports[-1].read_text().strip().splitlines()[-1]
            return f"env worker died: {last_line} (traceback in {reports[-1]})"
        return (
            f"env worker died without reporting an exception ({type(exc).__name__}: {exc}); "
            "a signal (out of memory, a crash inside the simulator) is the likely cause"
        )

    def sync_policy(self) -> None:
        """Push the learner's current weights and normaliser statistics to the workers."""
        if self._env is None:
            self._collector.update_policy_weights_()

    def shutdown(self) -> None:
        """Stop workers and release envs."""
        try:
            self._collector.shutdown()
        except Exception:  # pragma: no cover - best effort at teardown
            pass


def episode_statistics(batch: TensorDictBase, version: int) -> dict[str, float]:
    """``train/*``: the means of every statistic the env reports over the batch's episodes run
    under the params of ``version`` (only those count for the current stage), their count,
    and the number of unstable episodes of any version."""
    done = batch.get(("next", "done")).squeeze(-1)
    sel = done & (batch.get(("next", "params_version")) == version)
    episode = batch.get(("next", "episode"))
    out = {
        "train/episodes": float(sel.sum()),
        "train/unstable_episodes": float(episode.get(UNSTABLE)[done].sum()),
    }
    if sel.any():
        # Every statistic the env reports (a gymnasium task's metrics come from its config).
        for key in episode.keys():
            if key not in (UNSTABLE, CONDITION):
                out[f"train/{key}"] = float(episode.get(key)[sel].mean())
    return out
