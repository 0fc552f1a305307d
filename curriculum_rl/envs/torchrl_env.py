"""TorchRL view of a :class:`BatchedEnv`: one ``EnvBase`` of batch size ``[N]``.

The adapter also carries what the recurrent policy and the curriculum need, so no extra
transforms sit on the hot path:

* ``is_init`` — true on the first step of an episode (the LSTM resets its state there);
* zero-initialised recurrent-state entries (``recurrent_state``: name -> shape), which the
  policy writes under ``("next", name)`` and TorchRL carries to the next step;
* ``params_version`` — the version of the task params the env's *current episode* runs with,
  so the trainer counts frames per stage exactly (params apply at episode starts only);
* ``("episode", <stat>)`` — per-episode statistics, meaningful where ``done``.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from curriculum_rl.envs.batched import BatchedEnv, episode_keys


class TorchRLBatchedEnv(EnvBase):
    """Wrap a :class:`BatchedEnv` for TorchRL collectors.

    Args:
        make_env: zero-argument factory of the batched env (called here, i.e. inside the
            collector's worker process when used with ``MultiSyncCollector``).
        recurrent_state: name -> per-env shape of recurrent-state entries to zero at resets.
        seed: seed of the wrapped env.
        params_version: version tag of the params ``make_env`` built the env with.
        fault_dir: where an exception raised by the env is written (with its traceback) before
            it propagates, so a parent process can report a dead worker's cause.
    """

    def __init__(
        self,
        make_env: Callable[[], BatchedEnv],
        recurrent_state: Mapping[str, Sequence[int]] | None = None,
        seed: int | None = None,
        params_version: int = 0,
        fault_dir: str | Path | None = None,
    ) -> None:
        self._fault_dir = Path(fault_dir) if fault_dir is not None else None
        env = make_env()
        n = env.num_envs
        super().__init__(batch_size=torch.Size([n]), device="cpu")
        self.batched = env
        self._recurrent = {k: tuple(v) for k, v in (recurrent_state or {}).items()}
        self._episode_keys = episode_keys(env)
        self._version = int(params_version)
        self._env_version = torch.full((n,), self._version, dtype=torch.int64)
        obs = {
            "observation": Unbounded((n, env.observation_size), dtype=torch.float32),
            "is_init": Categorical(2, (n, 1), dtype=torch.bool),
            "params_version": Unbounded((n,), dtype=torch.int64),
            "episode": Composite(
                {k: Unbounded((n,), dtype=torch.float32) for k in self._episode_keys},
                shape=(n,),
            ),
        }
        obs.update({k: Unbounded((n, *shape)) for k, shape in self._recurrent.items()})
        self.observation_spec = Composite(obs, shape=(n,))
        self.action_spec = Bounded(-1.0, 1.0, (n, env.action_size), dtype=torch.float32)
        self.reward_spec = Unbounded((n, 1), dtype=torch.float32)
        self.done_spec = Composite(
            {
                k: Categorical(2, (n, 1), dtype=torch.bool)
                for k in ("done", "terminated", "truncated")
            },
            shape=(n,),
        )
        self._zeros_episode = {k: torch.zeros(n) for k in self._episode_keys}
        if seed is not None:
            self.batched.seed(int(seed))

    # Parameters travel to every worker through this method (see ``broadcast_params``).
    def set_params(self, params: Any, version: int) -> None:
        """Use ``params`` (tagged ``version``) from each env's next episode start on."""
        self.batched.set_params(params)
        self._version = int(version)

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            self.batched.seed(int(seed))

    def _reset(self, tensordict: TensorDictBase | None, **kwargs: Any) -> TensorDictBase:
        n = self.batch_size[0]
        mask_t = None if tensordict is None else tensordict.get("_reset", None)
        if mask_t is None:
            mask = np.ones(n, dtype=bool)
        else:
            mask = mask_t.reshape(n).numpy()
        try:
            obs = self.batched.reset(None if mask.all() else mask)
        except Exception as exc:
            self._record_fault(exc)
            raise
        mask_torch = torch.from_numpy(mask)
        self._env_version[mask_torch] = self._version
        out = {
            "observation": torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32)),
            "is_init": mask_torch.clone().unsqueeze(-1),
            "params_version": self._env_version.clone(),
            "episode": dict(self._zeros_episode),
            "done": torch.zeros(n, 1, dtype=torch.bool),
            "terminated": torch.zeros(n, 1, dtype=torch.bool),
            "truncated": torch.zeros(n, 1, dtype=torch.bool),
        }
        out.update({k: torch.zeros(n, *shape) for k, shape in self._recurrent.items()})
        return TensorDict(out, batch_size=self.batch_size)

    def _record_fault(self, exc: BaseException) -> None:
        if self._fault_dir is None:
            return
        self._fault_dir.mkdir(parents=True, exist_ok=True)
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        (self._fault_dir / f"env_pid{os.getpid()}.txt").write_text(text)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().numpy()
        try:
            result = self.batched.step(action)
        except Exception as exc:
            self._record_fault(exc)
            raise
        n = self.batch_size[0]
        terminated = torch.from_numpy(np.asarray(result.terminated, dtype=bool)).view(n, 1)
        truncated = torch.from_numpy(np.asarray(result.truncated, dtype=bool)).view(n, 1)
        episode = {
            k: torch.from_numpy(np.asarray(result.episode[k], dtype=np.float32))
            for k in self._episode_keys
        }
        out = {
            "observation": torch.from_numpy(
                np.ascontiguousarray(result.observation, dtype=np.float32)
            ),
            "reward": torch.from_numpy(np.asarray(result.reward, dtype=np.float32)).view(n, 1),
            "done": terminated | truncated,
            "terminated": terminated,
            "truncated": truncated,
            "is_init": torch.zeros(n, 1, dtype=torch.bool),
            "params_version": self._env_version.clone(),
            "episode": episode,
        }
        return TensorDict(out, batch_size=self.batch_size)

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.batched.close()
        super().close(raise_if_closed=raise_if_closed)
