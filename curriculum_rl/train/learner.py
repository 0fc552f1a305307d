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
import logging
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.curriculum.curriculum import Curriculum
from curriculum_rl.models.normalization import RewardScaler
from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic
from curriculum_rl.run_objects import to_container
from curriculum_rl.train.checkpoint import (
    CheckpointError,
    TrainingState,
    list_checkpoints,
    load_checkpoint,
    load_newest_readable,
)
from curriculum_rl.train.ppo import PPO

log = logging.getLogger(__name__)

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

    def take_from(self, path: Path, state: TrainingState) -> dict[str, Any]:
        """Take a checkpoint's learner state into a new run (``init_from``): networks and
        normaliser, reward statistics, and the optimizer where its shapes fit. Returns what was
        taken, for the ``init_from`` event."""
        obs_dim, act_dim = self.actor.trunk.lstm.input_size, self.actor.head.mean.out_features
        theirs = (state.obs_dim, state.act_dim)
        if theirs != (obs_dim, act_dim):
            raise ConfigError(
                f"init_from={path} has observation/action sizes {theirs}, this task's env "
                f"{(obs_dim, act_dim)} (check task.env, e.g. task.env.observation)"
            )
        self.actor.load_state_dict(state.actor)
        self.critic.load_state_dict(state.critic)
        taken = ["actor", "critic", "observation normaliser"]
        if state.reward_scaler is not None:
            self.load_reward_statistics(state.reward_scaler)
            taken.append("reward-scaler statistics")
        misfit = optimizer_misfit(state.optimizer, self.ppo.parameters)
        if misfit is None:
            self.ppo.load_state_dict(state.optimizer)
            taken.append("optimizer")
        return {
            "path": str(path),
            "source_frames": int(state.counters.frames),
            "source_stage": state.stage_name,
            "taken": taken,
            "optimizer": "loaded" if misfit is None else f"not loaded: {misfit}",
        }


class StageBest:
    """The current stage's best evaluated learner snapshot; ``state`` is what checkpoints hold
    (``stage_best``), or ``None``.

    A tie goes to the later evaluation: the same score after more training. (sb3's
    ``EvalCallback`` keeps the earlier, but its mean reward never ties; a solved fraction
    does, at 0 for whole stages early on, where keeping the first snapshot handed the next
    stage the weights of the stage's first evaluation and threw its training away.)"""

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
            if self.sign * (float(value) - best["value"]) < 0.0:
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

    def hand_off(
        self, mode: str, learner: Learner, previous: int, frame: int, value: float | None
    ) -> dict[str, Any]:
        """Load the weights the stage after ``previous`` starts from into ``learner``: with
        ``mode="best"`` its best snapshot, if there is one, else the current weights (at
        ``frame``, with the last evaluation's ``value``). Returns the fields that say which:
        ``handoff``, ``handoff_frame``, ``handoff_value`` and why ``best`` was not used."""
        best = self.take(previous)
        if mode == "best" and best is not None:
            learner.load(best)
            return {
                "handoff": "best",
                "handoff_frame": best["frame"],
                "handoff_value": best["value"],
            }
        value = float(value) if value is not None and math.isfinite(value) else None
        fields: dict[str, Any] = {
            "handoff": "current",
            "handoff_frame": frame,
            "handoff_value": value,
        }
        if mode == "best":
            fields["handoff_note"] = (
                f"no best-evaluation snapshot of stage {previous} (none evaluated, or resumed "
                "from a checkpoint without one): continued from the current weights"
            )
        return fields


def resolve_resume(cfg: Any, run_dir: str | Path) -> str | None:
    """What a run resumes from: ``cfg.resume``; ``auto`` = ``run_dir`` if it holds a checkpoint."""
    resume = cfg.get("resume")
    if resume == "auto":  # continue this run directory if it has a checkpoint (requeues)
        found = list_checkpoints(Path(run_dir).expanduser() / "checkpoints")
        return str(run_dir) if found else None
    return str(resume) if resume else None


@dataclass
class StartingPoint:
    """Where a run starts.

    Attributes:
        cfg: the run config, with the network sizes a checkpoint it starts from fixes.
        resumed: the checkpoint a resumed run continues (``None`` for a new run).
        resume_path: its file.
        skipped: why newer checkpoints were not used (``resume=auto`` after a crash).
        init_source: ``(path, state)`` of ``init_from`` for a new run from other weights.
    """

    cfg: Any
    resumed: TrainingState | None = None
    resume_path: Path | None = None
    skipped: list[str] = field(default_factory=list)
    init_source: tuple[Path, TrainingState] | None = None


def find_starting_point(cfg: Any, run_dir: Path, curriculum: Curriculum) -> StartingPoint:
    """A checkpoint to resume (``resume``; ``auto`` takes the newest readable one, as a
    requeued job must), or a new run with ``curriculum`` put on ``curriculum.start_stage``,
    from ``init_from``'s checkpoint if given."""
    resume = resolve_resume(cfg, run_dir)
    if not resume:
        start_at(curriculum, cfg.curriculum.get("start_stage"))
        if not cfg.get("init_from"):
            return StartingPoint(cfg)
        source = load_checkpoint(cfg.init_from)
        return StartingPoint(adopt_architecture(cfg, *source), init_source=source)
    skipped: list[str] = []
    if cfg.get("resume") == "auto":
        path, state, skipped = load_newest_readable(Path(run_dir) / "checkpoints")
        if skipped:
            log.warning(
                "resume=auto: continuing from %s, the newest readable checkpoint; skipped: %s",
                path,
                "; ".join(skipped),
            )
    else:
        path, state = load_checkpoint(resume)
    check_resume_source(cfg, state)
    if state.config.get("init_from"):
        # a run started from another run's weights keeps that checkpoint's sizes
        cfg = adopt_architecture(cfg, path, state)
    _check_resume_compatible(cfg, path, state)
    return StartingPoint(cfg, state, path, skipped)


def start_at(curriculum: Curriculum, ref: str | int | None) -> None:
    """Put a new run's curriculum on ``curriculum.start_stage`` (name or index)."""
    if ref is None:
        return
    try:
        curriculum.start_at(curriculum.stage_index(ref))
    except ValueError as exc:
        raise ConfigError(f"curriculum.start_stage={ref!r}: {exc}") from exc


def _check_resume_compatible(cfg: Any, path: Path, state: TrainingState) -> None:
    if state.task != cfg.task.name:
        raise CheckpointError(
            f"checkpoint {path} is for task {state.task!r}, not {cfg.task.name!r}"
        )
    for key in ("lstm_hidden", "lstm_layers", "mlp_hidden"):
        if state.config["algo"][key] != to_container(cfg.algo[key]):
            raise CheckpointError(
                f"checkpoint {path} has algo.{key}={state.config['algo'][key]}, "
                f"the config says {cfg.algo[key]}"
            )


def check_resume_source(cfg: Any, resumed: TrainingState) -> None:
    """Refuse ``init_from`` with ``resume`` of a run it did not start (``resumed``: that
    checkpoint's state).

    A run started with ``init_from`` keeps it in its saved config, so resuming it (or a requeue
    with ``resume=auto`` and the same command line) names the same source: that is no conflict.
    """
    init_from = cfg.get("init_from")
    if init_from and resumed.config.get("init_from") != init_from:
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


def adopt_architecture(cfg: Any, path: Path, state: TrainingState) -> Any:
    """``cfg`` with the network sizes of the checkpoint's config (a copy if changed): those of
    ``init_from``, or of a resumed run that was started from one."""
    saved = state.config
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
        path, state = load_checkpoint(cfg.init_from)
        architecture_changes(cfg, state.config, path, explicit)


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
