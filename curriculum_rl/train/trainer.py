"""The training entry function: task → envs → LSTM actor/critic → collector → GAE/PPO → logger →
curriculum, in one readable loop.

Loop: collect a batch → count frames per stage → scale rewards → advantages → PPO epochs →
update normalisation → every ``eval.every_frames``: evaluate (keeping a snapshot of the stage's
best evaluation), ``curriculum.observe``, transition if promoted (the next stage starts from that
snapshot with ``curriculum.handoff=best``) → checkpoint and log. Faults (non-finite values, dead
env workers) stop the run with a clear message and keep the last good checkpoint.

A run can also start mid-curriculum (``curriculum.start_stage``) and from another run's
weights (``init_from``): a new run, frames 0, whose networks, normaliser, reward-scaler
statistics and (shapes permitting) optimizer state come from the checkpoint.
"""

from __future__ import annotations

import copy
import json
import math
import random
import signal
import sys
import threading
import time
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from curriculum_rl.build import (
    ConfigError,
    EnvFactory,
    build_curriculum,
    resolve_env_config,
    to_container,
)
from curriculum_rl.curriculum.curriculum import Curriculum
from curriculum_rl.curriculum.transition import HANDOFFS, StageTransition
from curriculum_rl.envs.batched import EPISODE_LENGTH, EPISODE_RETURN, UNSTABLE
from curriculum_rl.models.normalization import RewardScaler, RunningMeanStd
from curriculum_rl.models.policy import CollectorPolicy
from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic
from curriculum_rl.registry import TaskPlugin, load_task
from curriculum_rl.train.checkpoint import (
    CheckpointError,
    checkpoint_path,
    library_versions,
    list_checkpoints,
    load_checkpoint,
    load_newest_readable,
    prune_checkpoints,
    rng_state,
    save_checkpoint,
    set_rng_state,
    version_changes,
)
from curriculum_rl.train.collection import EnvWorkerError, ExperienceCollector
from curriculum_rl.train.evaluation import evaluate
from curriculum_rl.train.plots import plot_learning_curve
from curriculum_rl.train.ppo import PPO, TrainingDivergedError
from curriculum_rl.train.run_dir import MetricsLogger, RunDir


@dataclass
class TrainResult:
    """Where a run ended.

    Attributes:
        run_dir: the run directory.
        frames: global frames collected.
        stage: index of the stage the run ended in.
        stage_name: its name.
        curriculum_finished: the last stage's criterion fired.
        last_metrics: the last evaluation's metrics.
    """

    run_dir: Path
    frames: int
    stage: int
    stage_name: str
    curriculum_finished: bool
    last_metrics: dict[str, float]


@dataclass
class Counters:
    """Frame and iteration counters (checkpointed)."""

    frames: int = 0
    frames_in_stage: int = 0
    iterations: int = 0
    last_eval_frame: int = 0
    last_ckpt_frame: int = 0
    # Seconds of training up to the checkpoint, summed over resumes (metrics' wall_time_s axis).
    wall_time_s: float = 0.0


def build_networks(cfg: Any, obs_dim: int, act_dim: int) -> tuple[RecurrentActor, RecurrentCritic]:
    """Actor and critic sharing one observation normaliser (as VecNormalize in front of both)."""
    a = cfg.algo
    norm = RunningMeanStd(obs_dim, clip=float(a.obs_clip))
    mlp = tuple(int(w) for w in a.mlp_hidden)
    actor = RecurrentActor(
        norm, obs_dim, act_dim, int(a.lstm_hidden), mlp, float(a.log_std_init), int(a.lstm_layers)
    )
    critic = RecurrentCritic(norm, obs_dim, int(a.lstm_hidden), mlp, int(a.lstm_layers))
    return actor, critic


# Network sizes a checkpoint's weights fix: init_from takes them from the checkpoint's config.
ARCHITECTURE_KEYS = ("lstm_hidden", "lstm_layers", "mlp_hidden", "log_std_init")


def resolve_resume(cfg: Any, run_dir: str | Path) -> str | None:
    """What a run resumes from: ``cfg.resume``; ``auto`` = ``run_dir`` if it holds a checkpoint."""
    resume = cfg.get("resume")
    if resume == "auto":  # continue this run directory if it has a checkpoint (requeues)
        found = list_checkpoints(Path(run_dir).expanduser() / "checkpoints")
        return str(run_dir) if found else None
    return str(resume) if resume else None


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


def check_init_from(cfg: Any, run_dir: str | Path, explicit: Collection[str]) -> None:
    """Fail before any work if the command line sets network sizes ``init_from`` conflicts with
    (the trainer itself takes the checkpoint's sizes; only the command line knows what was set)."""
    if cfg.get("init_from") and not resolve_resume(cfg, run_dir):
        path, payload = load_checkpoint(cfg.init_from)
        architecture_changes(cfg, payload["config"], path, explicit)


def recurrent_state_spec(actor: RecurrentActor, critic: RecurrentCritic) -> dict[str, tuple]:
    """The recurrent-state entries the envs must zero at episode starts."""
    a, c = actor.trunk.state_shape, critic.trunk.state_shape
    return {"actor_h": a, "actor_c": a, "critic_h": c, "critic_c": c}


class Trainer:
    """One run. Use :func:`train`; the class exists to keep the loop's helpers together."""

    def __init__(self, cfg: DictConfig, run_dir: str | Path) -> None:
        self.run = RunDir(run_dir)
        torch.set_num_threads(int(cfg.collector.torch_threads))
        self.plugin: TaskPlugin = load_task(cfg.task.name)
        self.env_config = resolve_env_config(self.plugin, cfg.task.get("env"))
        self.curriculum: Curriculum = build_curriculum(self.plugin, cfg.curriculum)
        resume = resolve_resume(cfg, self.run.root)
        handoff = _check_start_options(cfg)
        self.resume_payload, init_source = None, None
        self._skipped_checkpoints: list[str] = []
        if resume and cfg.get("resume") == "auto":  # a requeue: the newest readable one
            path, self.resume_payload, self._skipped_checkpoints = load_newest_readable(
                self.run.checkpoints
            )
        elif resume:
            path, self.resume_payload = load_checkpoint(resume)
        self._resume_path = path if resume else None
        if self._skipped_checkpoints:
            print(
                f"resume=auto: continuing from {path}, the newest readable checkpoint; skipped: "
                + "; ".join(self._skipped_checkpoints),
                file=sys.stderr,
            )
        if resume:
            if self.resume_payload["config"].get("init_from"):
                # a run started from another run's weights keeps that checkpoint's sizes
                cfg = self._adopt_architecture(cfg, path, self.resume_payload)
            self.cfg = cfg
            self._check_resume_compatible(path, self.resume_payload)
        else:
            self._start_at(cfg.curriculum.get("start_stage"))
            if cfg.get("init_from"):
                init_source = load_checkpoint(cfg.init_from)
                cfg = self._adopt_architecture(cfg, *init_source)
        self.cfg = cfg
        self.base_algo = to_container(cfg.algo)
        self._check_batch_shapes(self.curriculum.algo_settings(self.base_algo))
        self.counters = Counters()
        self._seed(int(cfg.seed))
        probe = self.plugin.make_env(1, self.curriculum.stage.params, self.env_config, 0)
        obs_dim, act_dim = probe.observation_size, probe.action_size
        probe.close()
        self.actor, self.critic = build_networks(cfg, obs_dim, act_dim)
        self.obs_norm = self.actor.trunk.obs_norm
        self.ppo = PPO(self.actor, self.critic, self.curriculum.algo_settings(self.base_algo))
        num_envs = int(cfg.collector.num_envs)
        self.reward_scaler = RewardScaler(
            num_envs, float(cfg.algo.gamma), clip=float(cfg.algo.reward_clip)
        )
        # The current stage's best evaluated learner state (see _track_stage_best).
        self.stage_best: dict[str, Any] | None = None
        self._init_event: dict[str, Any] | None = None
        if self.resume_payload is not None:
            self._restore(self.resume_payload)
        elif init_source is not None:  # a new run from another run's learner state
            self._init_event = self._init_from(*init_source, obs_dim, act_dim)
        self.transition = StageTransition(
            reset_optimizer=bool(cfg.curriculum.reset_optimizer),
            reset_normalizer=bool(cfg.curriculum.reset_normalizer),
            checkpoint=bool(cfg.checkpoint.on_transition),
            handoff=handoff,
        )
        self._transition_ckpts: set[Path] = set()
        self.logger = MetricsLogger(
            self.run,
            tensorboard=cfg.logger.backend == "tensorboard",
            elapsed_before=self.counters.wall_time_s,
        )
        self.last_metrics: dict[str, float] = {}
        self.versions = library_versions()
        self._collector: ExperienceCollector | None = None
        self._eval_env = None

    # ----------------------------------------------------------------- setup helpers
    def _seed(self, seed: int) -> None:
        torch.manual_seed(seed)
        np.random.seed(seed % 2**32)
        random.seed(seed)

    def _check_batch_shapes(self, settings: Mapping[str, Any]) -> None:
        c = self.cfg.collector
        steps, rollout = int(settings["steps_per_env"]), int(c.rollout_length)
        if steps % rollout:
            raise ConfigError(
                f"algo.steps_per_env={steps} must be a multiple of "
                f"collector.rollout_length={rollout}"
            )
        seq, mb = int(settings["sequence_length"]), int(settings["minibatch_size"])
        if steps % seq or mb % seq:
            raise ConfigError(
                f"algo.sequence_length={seq} must divide algo.steps_per_env={steps} and "
                f"algo.minibatch_size={mb}"
            )
        if mb > steps * int(c.num_envs):
            raise ConfigError(
                f"algo.minibatch_size={mb} exceeds a batch of "
                f"{steps} x {c.num_envs} = {steps * int(c.num_envs)} frames"
            )

    def _check_resume_compatible(self, path: Path, payload: Mapping[str, Any]) -> None:
        saved = payload["config"]
        if saved["task"]["name"] != self.cfg.task.name:
            raise CheckpointError(
                f"checkpoint {path} is for task {saved['task']['name']!r}, "
                f"not {self.cfg.task.name!r}"
            )
        for key in ("lstm_hidden", "lstm_layers", "mlp_hidden"):
            if saved["algo"][key] != to_container(self.cfg.algo[key]):
                raise CheckpointError(
                    f"checkpoint {path} has algo.{key}={saved['algo'][key]}, "
                    f"the config says {self.cfg.algo[key]}"
                )

    def _restore(self, payload: Mapping[str, Any]) -> None:
        self.actor.load_state_dict(payload["actor"])
        self.critic.load_state_dict(payload["critic"])
        self.curriculum.load_state_dict(payload["curriculum"])
        self.ppo.apply_settings(self.curriculum.algo_settings(self.base_algo))
        self.ppo.load_state_dict(payload["optimizer"])
        # Episodes restart on resume, so their running returns start from zero, for whatever
        # env count this run has (another machine, another worker layout).
        self._load_reward_statistics(payload["reward_scaler"])
        self.counters = Counters(**payload["counters"])
        self.stage_best = payload.get("stage_best")  # absent in checkpoints before hand-offs
        set_rng_state(payload["rng"])

    def _record_versions(self) -> None:
        """Write ``versions.json``; on resume, warn (and log an event) where they changed."""
        (self.run.root / "versions.json").write_text(json.dumps(self.versions, indent=2) + "\n")
        if self.resume_payload is None:
            return
        changed = version_changes(self.resume_payload.get("versions"), self.versions)
        if changed:
            text = ", ".join(f"{k} {a} -> {b}" for k, (a, b) in changed.items())
            print(
                f"warning: resuming with other versions than the checkpoint's: {text}",
                file=sys.stderr,
            )
            self.run.event("versions_changed", changes=changed)

    def _start_at(self, ref: str | int | None) -> None:
        """Put a new run's curriculum on ``curriculum.start_stage`` (name or index)."""
        if ref is None:
            return
        try:
            self.curriculum.start_at(self.curriculum.stage_index(ref))
        except ValueError as exc:
            raise ConfigError(f"curriculum.start_stage={ref!r}: {exc}") from exc

    def _adopt_architecture(
        self, cfg: DictConfig, path: Path, payload: Mapping[str, Any]
    ) -> DictConfig:
        """``cfg`` with the network sizes of the checkpoint's config (a copy if changed): those
        of ``init_from``, or of a resumed run that was started from one."""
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

    def _init_from(
        self, path: Path, payload: Mapping[str, Any], obs_dim: int, act_dim: int
    ) -> dict[str, Any]:
        """Take a checkpoint's learner state into this new run; returns the ``init_from`` event."""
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
            self._load_reward_statistics(payload["reward_scaler"])
            taken.append("reward-scaler statistics")
        misfit = _optimizer_misfit(payload["optimizer"], self.ppo.parameters)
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
            "architecture": {k: to_container(self.cfg.algo[k]) for k in ARCHITECTURE_KEYS},
            "start_stage": self.curriculum.stage.name,
        }

    def _load_reward_statistics(self, state: Mapping[str, Any]) -> None:
        """Reward-scaling statistics from ``state``; the running returns stay, they belong to
        this run's episodes in progress (and its env count)."""
        own = self.reward_scaler.state_dict()
        self.reward_scaler.load_state_dict({**state, "returns": own["returns"]})

    # ----------------------------------------------------------- stage hand-off
    def _learner_state(self) -> dict[str, Any]:
        """Deep copies of what a hand-off restores (the normaliser is in actor and critic)."""
        return copy.deepcopy(
            {
                "actor": self.actor.state_dict(),
                "critic": self.critic.state_dict(),
                "optimizer": self.ppo.state_dict(),
                "reward_scaler": self.reward_scaler.state_dict(),
            }
        )

    def _track_stage_best(self, eval_metrics: Mapping[str, float]) -> None:
        """Snapshot the learner if this evaluation is the stage's best so far by its promotion
        metric (``eval/<primary metric>``; ties keep the earlier one, as sb3's EvalCallback)."""
        if self.curriculum.is_last:
            return  # nothing to hand over to
        key = f"eval/{self.plugin.primary_metric}"
        value = eval_metrics.get(key)
        if value is None or not math.isfinite(float(value)):
            return
        best = self.stage_best
        if best is not None and best["stage"] == self.curriculum.index:
            sign = 1.0 if _higher_is_better(self.plugin) else -1.0
            if sign * (float(value) - best["value"]) <= 0.0:
                return
        self.stage_best = {
            "stage": self.curriculum.index,
            "frame": self.counters.frames,
            "metric": key,
            "value": float(value),
            **self._learner_state(),
        }

    def _load_learner_state(self, state: Mapping[str, Any]) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.ppo.load_state_dict(state["optimizer"])
        self._load_reward_statistics(state["reward_scaler"])
        if self._collector is not None:
            self._collector.sync_policy()

    # ----------------------------------------------------------- TransitionTarget
    def hand_off(self, mode: str) -> dict[str, Any]:
        best, self.stage_best = self.stage_best, None
        previous = self.curriculum.index - 1
        if mode == "best" and best is not None and best["stage"] == previous:
            self._load_learner_state(best)
            return {
                "handoff": "best",
                "handoff_frame": best["frame"],
                "handoff_value": best["value"],
            }
        value = self.last_metrics.get(f"eval/{self.plugin.primary_metric}")
        value = float(value) if value is not None and math.isfinite(value) else None
        fields: dict[str, Any] = {
            "handoff": "current",
            "handoff_frame": self.counters.frames,
            "handoff_value": value,
        }
        if mode == "best":
            fields["handoff_note"] = (
                f"no best-evaluation snapshot of stage {previous} (none evaluated, or resumed "
                "from a checkpoint without one): continued from the current weights"
            )
        return fields

    def set_env_params(self, params: Any, version: int) -> None:
        assert self._collector is not None
        self._collector.set_params(params, version)

    def apply_algo_settings(self, settings: Mapping[str, Any]) -> None:
        self._check_batch_shapes(settings)
        self.ppo.apply_settings(settings)

    def reset_optimizer(self) -> None:
        self.ppo.reset_optimizer()

    def reset_normalizer(self) -> None:
        self.obs_norm.reset_statistics()
        self.reward_scaler.reset_statistics()
        if self._collector is not None:
            self._collector.sync_policy()

    def log_event(self, kind: str, **fields: Any) -> None:
        self.run.event(kind, **fields)

    def save_checkpoint(self, reason: str) -> None:
        path = self._write_checkpoint()
        self._transition_ckpts.add(path)
        self.run.event("checkpoint", path=str(path), reason=reason)

    # ------------------------------------------------------------------ checkpoints
    def _write_checkpoint(self) -> Path:
        self.counters.wall_time_s = self.logger.elapsed()
        payload = {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "optimizer": self.ppo.state_dict(),
            "reward_scaler": self.reward_scaler.state_dict(),
            "curriculum": self.curriculum.state_dict(),
            # The stage's best evaluated learner state (plain data: ints, floats, a str and
            # state dicts of tensors), or None.
            "stage_best": self.stage_best,
            "counters": dict(self.counters.__dict__),
            "rng": rng_state(),
            "config": OmegaConf.to_container(self.cfg, resolve=True),
            "task": {"name": self.plugin.name, "obs_dim": self.actor.trunk.lstm.input_size},
            "versions": self.versions,
        }
        path = save_checkpoint(checkpoint_path(self.run.checkpoints, self.counters.frames), payload)
        self.counters.last_ckpt_frame = self.counters.frames
        prune_checkpoints(
            self.run.checkpoints,
            int(self.cfg.checkpoint.keep_last),
            self._transition_ckpts | {path},
        )
        return path

    # -------------------------------------------------------------------- the loop
    def run_training(self) -> TrainResult:
        cfg = self.cfg
        resumed = self.resume_payload is not None
        config_file = (
            self.run.root / f"config.resumed_{self.counters.frames}.yaml"
            if resumed
            else self.run.config
        )
        config_file.write_text(OmegaConf.to_yaml(cfg, resolve=True))
        if resumed:
            _discard_metrics_after(self.run.metrics, self.counters.frames)
        stage = self.curriculum.stage
        # A resumed run restarts its episodes: the env seed depends on where it resumes, so a
        # resumed run is reproducible from its checkpoint.
        env_seed = int(cfg.seed) + 7919 * self.counters.iterations
        self._collector = ExperienceCollector(
            EnvFactory(self.plugin.make_env, stage.params, self.env_config),
            CollectorPolicy(self.actor, self.critic),
            num_envs=int(cfg.collector.num_envs),
            workers=int(cfg.collector.workers),
            rollout_length=int(cfg.collector.rollout_length),
            seed=env_seed,
            recurrent_state=recurrent_state_spec(self.actor, self.critic),
            params_version=self.curriculum.index,
            fault_dir=self.run.root / "faults",
        )
        self.run.event(
            "resume" if resumed else "start",
            frames=self.counters.frames,
            stage=self.curriculum.index,
            task=self.plugin.name,
            **({"checkpoint": str(self._resume_path)} if resumed else {}),
            **(
                {"skipped_unreadable": self._skipped_checkpoints}
                if self._skipped_checkpoints
                else {}
            ),
        )
        if self._init_event is not None:
            self.run.event("init_from", **self._init_event)
        self._record_versions()
        self.run.write_timeline(self.curriculum.timeline)
        # Bring the envs and PPO to the current stage (no checkpoint for the run's own start).
        StageTransition(checkpoint=False).apply(
            self.curriculum,
            self,
            self.base_algo,
            self.counters.frames,
            "resume" if resumed else "run start",
            boundary=False,
        )
        progress = _progress(cfg, self.counters.frames)
        finished = False
        try:
            with _GracefulStop() as stop:
                while self.counters.frames < int(cfg.total_frames) and not finished:
                    finished = self._iteration(progress)
                    if stop.requested:  # between iterations the state is consistent: save it
                        path = self._write_checkpoint()
                        self.run.event(
                            "interrupted",
                            frames=self.counters.frames,
                            signal=stop.requested,
                            checkpoint=str(path),
                        )
                        stop.chain()
                        raise _Stopped
            self._final_eval_if_needed()
            self._write_checkpoint()
            self.run.event(
                "end",
                frames=self.counters.frames,
                stage=self.curriculum.index,
                curriculum_mastered=self.curriculum.mastered_last,
            )
        except _Stopped:
            raise KeyboardInterrupt from None
        except KeyboardInterrupt:  # a second interrupt: stop at once, keep what was saved
            last = list_checkpoints(self.run.checkpoints)
            self.run.event(
                "interrupted",
                frames=self.counters.frames,
                checkpoint=str(last[-1]) if last else None,
            )
            raise
        except (TrainingDivergedError, EnvWorkerError) as exc:
            self.run.event(
                "fault", error=type(exc).__name__, message=str(exc), frames=self.counters.frames
            )
            last = list_checkpoints(self.run.checkpoints)
            hint = f"; the last good checkpoint is {last[-1]}" if last else ""
            raise type(exc)(f"{exc} (at {self.counters.frames} frames){hint}") from exc
        finally:
            progress.close()
            self._shutdown()
        return TrainResult(
            self.run.root,
            self.counters.frames,
            self.curriculum.index,
            self.curriculum.stage.name,
            self.curriculum.mastered_last,
            self.last_metrics,
        )

    def _iteration(self, progress: Any) -> bool:
        cfg, c = self.cfg, self.counters
        t0 = time.perf_counter()
        batch = self._collect(int(self.ppo.settings["steps_per_env"]))
        t_collect = time.perf_counter() - t0
        obs = batch.get("observation")
        if (
            not torch.isfinite(obs).all()
            or not torch.isfinite(batch.get(("next", "observation"))).all()
        ):
            raise TrainingDivergedError("non-finite observation from the env")
        frames = batch.numel()
        version = batch.get("params_version")
        c.frames += frames
        c.frames_in_stage += int((version == self.curriculum.index).sum())
        c.iterations += 1
        metrics = self._episode_stats(batch)
        reward = batch.get(("next", "reward"))
        if bool(cfg.algo.normalize_rewards):
            done = batch.get(("next", "done")).squeeze(-1)
            scaled = self.reward_scaler.scale_batch(reward.squeeze(-1), done).unsqueeze(-1)
            batch.set(("next", "reward"), scaled)
        t1 = time.perf_counter()
        self.ppo.compute_advantages(batch)
        metrics.update(self.ppo.update(batch))
        if bool(cfg.algo.normalize_observations):
            self.obs_norm.update(obs)
        self._collector.sync_policy()
        t_update = time.perf_counter() - t1
        metrics.update(
            {
                "train/reward_raw_mean": float(reward.mean()),
                "time/collect_fps": frames / max(t_collect, 1e-9),
                "time/update_fps": frames / max(t_update, 1e-9),
                "time/fps": frames / max(t_collect + t_update, 1e-9),
                "curriculum/stage": float(self.curriculum.index),
                "curriculum/frames_in_stage": float(c.frames_in_stage),
            }
        )
        finished = False
        every = int(cfg.eval.every_frames)
        if every > 0 and c.frames - c.last_eval_frame >= every:
            finished = self._evaluate_and_observe(metrics)
        self.logger.log(metrics, c.frames)
        if c.frames - c.last_ckpt_frame >= int(cfg.checkpoint.every_frames):
            self._write_checkpoint()
            self._plot()
        progress.update(frames)
        progress.set_postfix_str(self._postfix(), refresh=False)
        return finished

    def _collect(self, steps_per_env: int) -> Any:
        rollout = int(self.cfg.collector.rollout_length)
        parts = [self._collector.next_batch() for _ in range(steps_per_env // rollout)]
        return parts[0] if len(parts) == 1 else torch.cat(parts, dim=1)

    def _episode_stats(self, batch: Any) -> dict[str, float]:
        done = batch.get(("next", "done")).squeeze(-1)
        # Only episodes run under the current stage's params count for its statistics.
        current = batch.get(("next", "params_version")) == self.curriculum.index
        sel = done & current
        episode = batch.get(("next", "episode"))
        out = {
            "train/episodes": float(sel.sum()),
            "train/unstable_episodes": float(episode.get(UNSTABLE)[done].sum()),
        }
        if sel.any():
            for key in (EPISODE_RETURN, EPISODE_LENGTH, *(m.name for m in self.plugin.metrics)):
                out[f"train/{key}"] = float(episode.get(key)[sel].mean())
        return out

    def _evaluate_and_observe(self, metrics: dict[str, float]) -> bool:
        cfg, c = self.cfg, self.counters
        c.last_eval_frame = c.frames
        params = [self.curriculum.stage.params]
        final_params = self.curriculum.stages[-1].params
        with_final = bool(cfg.eval.final_task) and not self.curriculum.is_last
        if with_final:
            params.append(final_params)
        if self._eval_env is None:
            self._eval_env = self.plugin.make_env(
                int(cfg.eval.num_envs), params[0], self.env_config, int(cfg.eval.seed)
            )
        results = evaluate(
            None,
            self.actor,
            params,
            int(cfg.eval.episodes),
            int(cfg.eval.num_envs),
            int(cfg.eval.seed),
            self.plugin.condition_names,
            env=self._eval_env,
        )
        eval_metrics = results[0].summary("eval/")
        if with_final:
            eval_metrics.update(results[1].summary("eval/final/"))
        elif cfg.eval.final_task:  # on the last stage the current stage is the final task
            eval_metrics.update(results[0].summary("eval/final/"))
        metrics.update(eval_metrics)
        self.last_metrics = eval_metrics
        self._track_stage_best(eval_metrics)
        decision = self.curriculum.observe({**metrics, **eval_metrics}, c.frames_in_stage, c.frames)
        metrics["curriculum/promoted"] = float(decision.promoted)
        if decision.promoted:
            c.frames_in_stage = 0
            self.run.event(
                "stage_end",
                stage=decision.from_stage,
                frames=c.frames,
                reason=decision.decision.reason,
                metric=decision.decision.metric,
                value=decision.decision.value,
            )
            self.transition.apply(
                self.curriculum, self, self.base_algo, c.frames, decision.decision.reason
            )
            metrics["curriculum/stage"] = float(self.curriculum.index)
            metrics["curriculum/frames_in_stage"] = 0.0
        elif decision.decision.promote:  # the last stage was mastered
            self.run.event("curriculum_mastered", frames=c.frames, reason=decision.decision.reason)
        self.run.write_timeline(self.curriculum.timeline)
        self._plot()
        return decision.finished

    def _final_eval_if_needed(self) -> None:
        if (
            int(self.cfg.eval.every_frames) > 0
            and self.counters.last_eval_frame < self.counters.frames
        ):
            metrics: dict[str, float] = {}
            self._evaluate_and_observe(metrics)
            self.logger.log(metrics, self.counters.frames)

    def _plot(self) -> None:
        if self.cfg.logger.plot:
            plot_learning_curve(self.run.root, self.plugin.primary_metric, self.run.figure)

    def _postfix(self) -> str:
        key = f"eval/{self.plugin.primary_metric}"
        value = self.last_metrics.get(key, math.nan)
        return f"stage {self.curriculum.index} {self.curriculum.stage.name} | {key} {value:.3f}"

    def _shutdown(self) -> None:
        if self._collector is not None:
            self._collector.shutdown()
        if self._eval_env is not None:
            self._eval_env.close()
        self.logger.close()
        if self.cfg.logger.plot and self.run.metrics.exists():
            try:
                self._plot()
            except Exception as exc:  # a figure must never cost the run's results
                self.run.event("plot_failed", message=str(exc))


def _check_start_options(cfg: Any) -> str:
    """Check ``curriculum.handoff`` and that ``init_from`` comes without ``resume``; returns the
    hand-off mode."""
    handoff = str(cfg.curriculum.get("handoff", "best"))
    if handoff not in HANDOFFS:
        raise ConfigError(f"curriculum.handoff={handoff!r}; choices: {', '.join(HANDOFFS)}")
    if cfg.get("init_from") and cfg.get("resume") and cfg.resume != "auto":
        raise ConfigError(
            f"init_from={cfg.init_from} starts a new run and resume={cfg.resume} continues one: "
            "give one of them"
        )
    return handoff


def _higher_is_better(plugin: TaskPlugin) -> bool:
    spec = next((m for m in plugin.metrics if m.name == plugin.primary_metric), None)
    return spec is None or spec.higher_is_better


def _optimizer_misfit(state: Mapping[str, Any], params: Sequence[torch.Tensor]) -> str | None:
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


_STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGUSR2") if hasattr(signal, name)
)


class _Stopped(Exception):
    """Raised out of the loop after a requested stop has been checkpointed."""


class _GracefulStop:
    """SIGINT/SIGTERM/SIGUSR2 (Ctrl-C, a SLURM preemption, submitit's warning before the time
    limit) finish the iteration, then stop with a checkpoint and hand the signal to the handler
    installed before (submitit's requeue); a second SIGINT stops at once. Only installed in the
    main thread."""

    def __init__(self) -> None:
        self.requested: str | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = signal.Signals(signum).name
        print(
            f"\n{self.requested}: stopping after this iteration with a checkpoint "
            "(press Ctrl-C again to stop now)",
            file=sys.stderr,
        )

    def chain(self) -> None:
        """Call the handler that was installed before ours for the requested signal (e.g. a
        cluster launcher's requeue handler), once the checkpoint is written."""
        sig = signal.Signals[self.requested] if self.requested else None
        previous = self._previous.get(sig) if sig is not None else None
        if callable(previous) and previous is not signal.default_int_handler:
            previous(int(sig), None)

    def __enter__(self) -> _GracefulStop:
        if threading.current_thread() is threading.main_thread():
            for sig in _STOP_SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _progress(cfg: Any, initial: int) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=int(cfg.total_frames),
        initial=initial,
        unit="frames",
        unit_scale=True,
        disable=not cfg.logger.progress,
        dynamic_ncols=True,
        smoothing=0.1,
    )


def _discard_metrics_after(path: Path, frames: int) -> None:
    """On resume, move metric rows past the checkpoint to ``metrics.discarded.csv``.

    Those frames are collected again; keeping both would double-count them in plots.
    """
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    if not lines:
        return
    header, keep, drop = lines[0], [lines[0]], []
    for line in lines[1:]:
        (keep if int(line.split(",", 1)[0]) <= frames else drop).append(line)
    if drop:
        discarded = path.with_name("metrics.discarded.csv")
        new = not discarded.exists()
        with open(discarded, "a") as f:
            if new:
                f.write(header)
            f.writelines(drop)
        tmp = path.with_suffix(".csv.tmp")
        tmp.write_text("".join(keep))
        tmp.replace(path)


def train(cfg: DictConfig, run_dir: str | Path) -> TrainResult:
    """Train ``cfg`` in ``run_dir`` (resuming from ``cfg.resume`` if set)."""
    return Trainer(cfg, run_dir).run_training()
