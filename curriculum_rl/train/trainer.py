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

import json
import logging
import math
import random
import signal
import sys
import threading
import time
from collections.abc import Mapping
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
from curriculum_rl.curriculum.criteria import criterion_progress
from curriculum_rl.curriculum.curriculum import Curriculum
from curriculum_rl.curriculum.transition import StageTransition
from curriculum_rl.envs.batched import CONDITION, UNSTABLE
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
from curriculum_rl.train.learner import (
    ARCHITECTURE_KEYS,
    Learner,
    StageBest,
    adopt_architecture,
    check_resume_source,
    resolve_resume,
)
from curriculum_rl.train.plots import curve_metrics, plot_learning_curve
from curriculum_rl.train.ppo import PPO, TrainingDivergedError
from curriculum_rl.train.run_dir import MetricsLogger, RunDir

log = logging.getLogger(__name__)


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


def needs_acting_copies(device: torch.device) -> bool:
    """Whether collection and evaluation need CPU copies of the networks (a learner off the
    CPU; the envs and their policy calls stay on the CPU)."""
    return device.type != "cpu"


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
        self.curriculum: Curriculum = build_curriculum(self.plugin, cfg.curriculum, self.env_config)
        handoff = str(cfg.curriculum.get("handoff", "best"))  # checked by validate_config
        cfg, init_source = self._starting_point(cfg)
        self.cfg = cfg
        self.base_algo = to_container(cfg.algo)
        self._check_batch_shapes(self.curriculum.algo_settings(self.base_algo))
        self.counters = Counters()
        self._seed(int(cfg.seed))
        probe = self.plugin.make_env(1, self.curriculum.stage.params, self.env_config, 0)
        obs_dim, act_dim = probe.observation_size, probe.action_size
        probe.close()
        # The learner (networks, PPO update, GAE) on `device`; envs, collection and evaluation
        # on the CPU with acting copies of the networks, synced after every update.
        self.device = torch.device(str(cfg.get("device", "cpu")))
        self.actor, self.critic = (m.to(self.device) for m in build_networks(cfg, obs_dim, act_dim))
        if needs_acting_copies(self.device):
            self.acting = build_networks(cfg, obs_dim, act_dim)
        else:
            self.acting = (self.actor, self.critic)
        self.obs_norm = self.actor.trunk.obs_norm
        self.ppo = PPO(self.actor, self.critic, self.curriculum.algo_settings(self.base_algo))
        num_envs = int(cfg.collector.num_envs)
        self.reward_scaler = RewardScaler(
            num_envs, float(cfg.algo.gamma), clip=float(cfg.algo.reward_clip)
        )
        self.learner = Learner(self.actor, self.critic, self.ppo, self.reward_scaler)
        # The current stage's best evaluated learner state, for the next stage's hand-off.
        self.stage_best = StageBest(_higher_is_better(self.plugin))
        self._init_event: dict[str, Any] | None = None
        if self.resume_payload is not None:
            self._restore(self.resume_payload)
        elif init_source is not None:  # a new run from another run's learner state
            self._init_event = {
                **self.learner.take_from(*init_source),
                "architecture": {k: to_container(cfg.algo[k]) for k in ARCHITECTURE_KEYS},
                "start_stage": self.curriculum.stage.name,
            }
        self.transition = StageTransition(
            reset_optimizer=bool(cfg.curriculum.reset_optimizer),
            reset_normalizer=bool(cfg.curriculum.reset_normalizer),
            checkpoint=bool(cfg.checkpoint.on_transition),
            handoff=handoff,
        )
        self._transition_ckpts: set[Path] = set()
        if self.resume_payload is not None:
            # Before the logger opens metrics.csv: the file is rewritten without those rows.
            _discard_metrics_after(self.run.metrics, self.counters.frames)
        self.logger = MetricsLogger(
            self.run,
            backend=str(cfg.logger.backend),
            elapsed_before=self.counters.wall_time_s,
            keep=curve_metrics(self.plugin.primary_metric),
            project=str(cfg.logger.get("project", "curriculum-rl")),
            offline=bool(cfg.logger.get("offline", False)),
            tracking_uri=cfg.logger.get("tracking_uri"),
        )
        self.last_metrics: dict[str, float] = {}
        self.versions = library_versions()
        self._collector: ExperienceCollector | None = None
        self._eval_env = None
        self._sync_policy()  # the acting copies start from the restored / initial weights

    # ----------------------------------------------------------------- setup helpers
    def _starting_point(self, cfg: DictConfig) -> tuple[DictConfig, Any]:
        """Where the run starts: a checkpoint to resume (``resume``; ``auto`` takes the newest
        readable one, as a requeued job must) into :attr:`resume_payload`, or a new run at
        ``curriculum.start_stage``, from ``init_from``'s checkpoint if given (returned). The
        config comes back with the network sizes such a checkpoint fixes."""
        resume = resolve_resume(cfg, self.run.root)
        self.resume_payload, self._resume_path = None, None
        self._skipped_checkpoints: list[str] = []
        if not resume:
            self._start_at(cfg.curriculum.get("start_stage"))
            if not cfg.get("init_from"):
                return cfg, None
            source = load_checkpoint(cfg.init_from)
            return adopt_architecture(cfg, *source), source
        if cfg.get("resume") == "auto":
            path, payload, self._skipped_checkpoints = load_newest_readable(self.run.checkpoints)
            if self._skipped_checkpoints:
                log.warning(
                    "resume=auto: continuing from %s, the newest readable checkpoint; skipped: %s",
                    path,
                    "; ".join(self._skipped_checkpoints),
                )
        else:
            path, payload = load_checkpoint(resume)
        check_resume_source(cfg, payload)
        self.resume_payload, self._resume_path = payload, path
        if payload["config"].get("init_from"):
            # a run started from another run's weights keeps that checkpoint's sizes
            cfg = adopt_architecture(cfg, path, payload)
        self._check_resume_compatible(cfg, path, payload)
        return cfg, None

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

    @staticmethod
    def _check_resume_compatible(cfg: Any, path: Path, payload: Mapping[str, Any]) -> None:
        saved = payload["config"]
        if saved["task"]["name"] != cfg.task.name:
            raise CheckpointError(
                f"checkpoint {path} is for task {saved['task']['name']!r}, not {cfg.task.name!r}"
            )
        for key in ("lstm_hidden", "lstm_layers", "mlp_hidden"):
            if saved["algo"][key] != to_container(cfg.algo[key]):
                raise CheckpointError(
                    f"checkpoint {path} has algo.{key}={saved['algo'][key]}, "
                    f"the config says {cfg.algo[key]}"
                )

    def _restore(self, payload: Mapping[str, Any]) -> None:
        self.actor.load_state_dict(payload["actor"])
        self.critic.load_state_dict(payload["critic"])
        self.curriculum.load_state_dict(payload["curriculum"])
        self.ppo.apply_settings(self.curriculum.algo_settings(self.base_algo))
        self.ppo.load_state_dict(payload["optimizer"])
        # Episodes restart on resume, so their running returns start from zero, for whatever
        # env count this run has (another machine, another worker layout).
        self.learner.load_reward_statistics(payload["reward_scaler"])
        self.counters = Counters(**payload["counters"])
        self.stage_best.state = payload.get("stage_best")  # absent before hand-offs existed
        set_rng_state(payload["rng"])

    def _record_versions(self) -> None:
        """Write ``versions.json``; on resume, warn (and log an event) where they changed."""
        (self.run.root / "versions.json").write_text(json.dumps(self.versions, indent=2) + "\n")
        if self.resume_payload is None:
            return
        changed = version_changes(self.resume_payload.get("versions"), self.versions)
        if changed:
            text = ", ".join(f"{k} {a} -> {b}" for k, (a, b) in changed.items())
            log.warning("resuming with other versions than the checkpoint's: %s", text)
            self.run.event("versions_changed", changes=changed)

    def _start_at(self, ref: str | int | None) -> None:
        """Put a new run's curriculum on ``curriculum.start_stage`` (name or index)."""
        if ref is None:
            return
        try:
            self.curriculum.start_at(self.curriculum.stage_index(ref))
        except ValueError as exc:
            raise ConfigError(f"curriculum.start_stage={ref!r}: {exc}") from exc

    # ----------------------------------------------------------- stage hand-off
    def _track_stage_best(self, eval_metrics: Mapping[str, float]) -> None:
        """Snapshot the learner if this evaluation is the stage's best so far by its promotion
        metric (``eval/<primary metric>``); the last stage hands over to nothing."""
        if not self.curriculum.is_last:
            key = f"eval/{self.plugin.primary_metric}"
            frames = self.counters.frames
            index = self.curriculum.index
            self.stage_best.observe(self.learner, index, frames, key, eval_metrics.get(key))

    # ----------------------------------------------------------- TransitionTarget
    def hand_off(self, mode: str) -> dict[str, Any]:
        previous = self.curriculum.index - 1
        best = self.stage_best.take(previous)
        if mode == "best" and best is not None:
            self.learner.load(best)
            self._sync_policy()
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

    def _sync_policy(self) -> None:
        """The learner's weights and normaliser to the acting copies and the env workers."""
        actor, critic = self.acting
        if actor is not self.actor:
            actor.load_state_dict(self.actor.state_dict())
            critic.load_state_dict(self.critic.state_dict())
        if self._collector is not None:
            self._collector.sync_policy()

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
        self._sync_policy()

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
            "stage_best": self.stage_best.state,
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
        stage = self.curriculum.stage
        # A resumed run restarts its episodes: the env seed depends on where it resumes, so a
        # resumed run is reproducible from its checkpoint.
        env_seed = int(cfg.seed) + 7919 * self.counters.iterations
        self._collector = ExperienceCollector(
            EnvFactory(self.plugin.make_env, stage.params, self.env_config),
            CollectorPolicy(*self.acting),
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
                    finished = self._iteration(progress, stop)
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

    def _iteration(self, progress: Any, stop: Any = None) -> bool:
        cfg, c = self.cfg, self.counters
        t0 = time.perf_counter()
        batch = self._collect(int(self.ppo.settings["steps_per_env"]), stop)
        if batch is None:  # a stop was requested mid-collection: nothing of it is counted
            return False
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
        if batch.device != self.device:
            batch = batch.to(self.device)
        self.ppo.compute_advantages(batch)
        metrics.update(self.ppo.update(batch))
        if bool(cfg.algo.normalize_observations):
            self.obs_norm.update(obs.to(self.device))
        self._sync_policy()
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

    def _collect(self, steps_per_env: int, stop: Any = None) -> Any:
        """One PPO batch, rollout by rollout; ``None`` if ``stop`` is requested before it is
        complete (a long batch, e.g. 4096 steps per env, must not outlast a preemption's
        warning time: the partial batch is dropped and the run checkpoints at once)."""
        rollout = int(self.cfg.collector.rollout_length)
        parts = []
        for _ in range(steps_per_env // rollout):
            if parts and stop is not None and stop.requested:
                return None
            parts.append(self._collector.next_batch())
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
            # Every statistic the env reports (a gymnasium task's metrics come from its config).
            for key in episode.keys():
                if key not in (UNSTABLE, CONDITION):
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
            self.acting[0],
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
        stage = self.curriculum.stage
        self.run.event(
            "evaluation",
            frames=c.frames,
            stage=self.curriculum.index,
            progress=criterion_progress(stage.criterion, c.frames_in_stage),
        )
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
            plot_learning_curve(
                self.run.root, self.plugin.primary_metric, self.run.figure, self.logger.kept
            )

    def _postfix(self) -> str:
        """The progress bar's text: the stage and how far it is from promotion."""
        stage = self.curriculum.stage
        progress = criterion_progress(stage.criterion, self.counters.frames_in_stage)
        return f"stage {self.curriculum.index} {stage.name} | {progress}"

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


def _higher_is_better(plugin: TaskPlugin) -> bool:
    spec = next((m for m in plugin.metrics if m.name == plugin.primary_metric), None)
    return spec is None or spec.higher_is_better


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
            f"\n{self.requested}: stopping with a checkpoint after this rollout "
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
    """Train ``cfg`` in ``run_dir`` (resuming from ``cfg.resume`` if set); the config is
    checked first (:func:`~curriculum_rl.config.validate.validate_config`)."""
    from curriculum_rl.config.validate import validate_config

    validate_config(cfg)
    return Trainer(cfg, run_dir).run_training()
