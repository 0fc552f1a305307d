"""The learner's state as data: what a stage hand-off, ``init_from`` and a resume move around.

* :class:`Learner` groups actor and critic (the observation normaliser lives in both), the PPO
  optimizer and the reward scaler; it snapshots and restores them as plain data (tensors and
  numbers, loadable with ``weights_only=True``).
* :class:`StageBest` keeps the current stage's best evaluated snapshot, from which the next
  stage starts with ``curriculum.handoff=best`` (the reference loaded each step's best model).
* ``init_from`` helpers: a new run takes another run's learner state and network sizes.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from curriculum_rl.build import ConfigError, to_container
from curriculum_rl.models.normalization import RewardScaler
from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic
from curriculum_rl.train.checkpoint import CheckpointError, list_checkpoints, load_checkpoint
from curriculum_rl.train.ppo import PPO

# Network sizes a checkpoint's weights fix: init_from takes them from the checkpoint's config.
ARCHITECTURE_KEYS = ("lstm_hidden", "lstm_layers", "mlp_hidden", "log_std_init")


@dataclass
class Learner:
    """What the PPO update changes: networks (with the normaliser), optimizer, reward scaler."""

    actor: RecurrentActor
    critic: RecurrentCritic
    ppo: PPO
    reward_scaler: RewardScaler

    def snapshot(self) -> dict[str, Any]:
        """Deep copies of the learner's state dicts."""
        return copy.deepcopy(
            {
                "actor": self.actor.state_dict(),
                "critic": self.critic.state_dict(),
                "optimizer": self.ppo.state_dict(),
                "reward_scaler": self.reward_scaler.state_dict(),
            }
        )

    def load(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`snapshot` (the reward scaler's statistics, see below)."""
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.ppo.load_state_dict(state["optimizer"])
        self.load_reward_statistics(state["reward_scaler"])

    def load_reward_statistics(self, state: Mapping[str, Any]) -> None:
        """Reward-scaling statistics from ``state``; the per-env running returns stay, they
        belong to this run's episodes (and its env count)."""
        own = self.reward_scaler.state_dict()
        self.reward_scaler.load_state_dict({**state, "returns": own["returns"]})

    def take_from(self, path: Path, payload: Mapping[str, Any]) -> dict[str, Any]:
        """Take a checkpoint's learner state into a new run (``init_from``): networks and
        normaliser, reward statistics, and the optimizer where its shapes fit. Returns what was
        taken, for the ``init_from`` event."""
        obs_dim, act_dim = self.actor.trunk.lstm.input_size, self.actor.head.mean.out_features
        theirs = (int(payload["task"]["obs_dim"]), int(payload["actor"]["head.mean.bias"].shape[0]))
        if theirs != (obs_dim, act_dim):
            raise ConfigError(
                f"init_from={path} has observation/action sizes {theirs}, this task's env "
                f"{(obs_dim, act_dim)} (check task.env, e.g. task.env.observation)"
            )
        self.actor.load_state_dict(payload["actor"])
        self.critic.load_state_dict(payload["critic"])
        taken = ["actor", "critic", "observation normaliser"]
        if payload.get("reward_scaler") is not None:
            self.load_reward_statistics(payload["reward_scaler"])
            taken.append("reward-scaler statistics")
        misfit = optimizer_misfit(payload["optimizer"], self.ppo.parameters)
        if misfit is None:
            self.ppo.load_state_dict(payload["optimizer"])
            taken.append("optimizer")
        source = payload["curriculum"]
        return {
            "path": str(path),
            "source_frames": int(payload["counters"]["frames"]),
            "source_stage": source["stage_names"][int(source["index"])],
            "taken": taken,
            "optimizer": "loaded" if misfit is None else f"not loaded: {misfit}",
        }


class StageBest:
    """The current stage's best evaluated learner snapshot (ties keep the earlier one, as sb3's
    ``EvalCallback``); ``state`` is what checkpoints hold (``stage_best``), or ``None``."""

    def __init__(self, higher_is_better: bool = True) -> None:
        self.sign = 1.0 if higher_is_better else -1.0
        self.state: dict[str, Any] | None = None

    def observe(
        self, learner: Learner, stage: int, frame: int, metric: str, value: float | None
    ) -> None:
        """Keep a snapshot if ``value`` is the stage's best so far."""
        if value is None or not math.isfinite(float(value)):
            return
        best = self.state
        if best is not None and best["stage"] == stage:
            if self.sign * (float(value) - best["value"]) <= 0.0:
                return
        self.state = {
            "stage": stage,
            "frame": frame,
            "metric": metric,
            "value": float(value),
            **learner.snapshot(),
        }

    def take(self, stage: int) -> dict[str, Any] | None:
        """The snapshot of ``stage`` (then forgotten), or ``None`` if there is none."""
        best, self.state = self.state, None
        return best if best is not None and best["stage"] == stage else None


def resolve_resume(cfg: Any, run_dir: str | Path) -> str | None:
    """What a run resumes from: ``cfg.resume``; ``auto`` = ``run_dir`` if it holds a checkpoint."""
    resume = cfg.get("resume")
    if resume == "auto":  # continue this run directory if it has a checkpoint (requeues)
        found = list_checkpoints(Path(run_dir).expanduser() / "checkpoints")
        return str(run_dir) if found else None
    return str(resume) if resume else None


def check_resume_source(cfg: Any, resumed: Mapping[str, Any]) -> None:
    """Refuse ``init_from`` with ``resume`` of a run it did not start (``resumed``: that
    checkpoint's payload).

    A run started with ``init_from`` keeps it in its saved config, so resuming it (or a requeue
    with ``resume=auto`` and the same command line) names the same source: that is no conflict.
    """
    init_from = cfg.get("init_from")
    if init_from and resumed["config"].get("init_from") != init_from:
        raise ConfigError(
            f"init_from={init_from} starts a new run and resume={cfg.resume} continues one: "
            "give one of them"
        )


def architecture_changes(
    cfg: Any, saved: Mapping[str, Any], source: Path, explicit: Collection[str] = ()
) -> dict[str, Any]:
    """The network sizes of a checkpoint's config (``saved``) that differ from ``cfg.algo``.

    A differing key set on the command line (``explicit``, e.g. ``{"algo.lstm_hidden"}``) is a
    :class:`ConfigError`: the checkpoint's weights fix it.
    """
    changes = {}
    for key in ARCHITECTURE_KEYS:
        theirs, ours = saved["algo"].get(key), to_container(cfg.algo[key])
        if theirs is None or theirs == ours:
            continue
        if f"algo.{key}" in explicit:
            raise ConfigError(
                f"algo.{key}={ours} conflicts with init_from={source}, whose networks have "
                f"algo.{key}={theirs}; leave algo.{key} unset (it is taken from the checkpoint)"
            )
        changes[key] = theirs
    return changes


def adopt_architecture(cfg: Any, path: Path, payload: Mapping[str, Any]) -> Any:
    """``cfg`` with the network sizes of the checkpoint's config (a copy if changed): those of
    ``init_from``, or of a resumed run that was started from one."""
    saved = payload["config"]
    if saved["task"]["name"] != cfg.task.name:
        raise CheckpointError(
            f"checkpoint {path} is for task {saved['task']['name']!r}, not {cfg.task.name!r}"
        )
    changes = architecture_changes(cfg, saved, path)
    if changes:
        cfg = copy.deepcopy(cfg)
        for key, value in changes.items():
            cfg.algo[key] = value
    return cfg


def check_init_from(cfg: Any, run_dir: str | Path, explicit: Collection[str]) -> None:
    """Fail before any work if the command line sets network sizes ``init_from`` conflicts with
    (the trainer itself takes the checkpoint's sizes; only the command line knows what was set)."""
    if cfg.get("init_from") and not resolve_resume(cfg, run_dir):
        path, payload = load_checkpoint(cfg.init_from)
        architecture_changes(cfg, payload["config"], path, explicit)


def optimizer_misfit(state: Mapping[str, Any], params: Sequence[torch.Tensor]) -> str | None:
    """Why an Adam state does not fit ``params`` (``None`` when it does)."""
    ids = [i for group in state.get("param_groups", ()) for i in group["params"]]
    if len(ids) != len(params):
        return f"it holds {len(ids)} parameter tensors, the networks have {len(params)}"
    for i, param in zip(ids, params, strict=True):
        for value in state.get("state", {}).get(i, {}).values():
            if torch.is_tensor(value) and value.dim() and value.shape != param.shape:
                return (
                    f"parameter {i} has shape {tuple(value.shape)} there, {tuple(param.shape)} here"
                )
    return None
