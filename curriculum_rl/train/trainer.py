"""The training loop, in TorchRL's order.

Set-up: env factory → networks → PPO (GAE, loss, optimizer) → collector → logger → curriculum
(the first stage set up). Each iteration: collect a batch → count frames per stage, scale
rewards → advantages → PPO epochs → update normalisation → every ``eval.every_frames``:
evaluate (keeping a snapshot of the stage's best evaluation), ``curriculum.observe``, carry out
the :class:`~curriculum_rl.curriculum.transition.TransitionPlan` if promoted (the next stage
starts from that snapshot with ``curriculum.handoff=best``) → log → checkpoint. Faults
(non-finite values, dead env workers) stop the run with a clear message and keep the last good
checkpoint.

A run can also start mid-curriculum (``curriculum.start_stage``) and from another run's weights
(``init_from``): a new run, frames 0, whose networks, normaliser, reward-scaler statistics and
(shapes permitting) optimizer state come from the checkpoint.
"""

from __future__ import annotations

import json
import logging
import random
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from curriculum_rl.curriculum.criteria import criterion_progress
from curriculum_rl.curriculum.curriculum import Outcome
from curriculum_rl.curriculum.transition import StageTransition, TransitionPlan
from curriculum_rl.models.normalization import RewardScaler
from curriculum_rl.models.policy import CollectorPolicy
from curriculum_rl.models.recurrent import build_networks, recurrent_state_spec
from curriculum_rl.registry import TaskPlugin, load_task
from curriculum_rl.run_objects import EnvFactory, build_curriculum, resolve_env_config, to_container
from curriculum_rl.train.checkpoint import (
    Counters,
    TrainingState,
    checkpoint_path,
    library_versions,
    prune_checkpoints,
    rng_state,
    save_checkpoint,
    set_rng_state,
    version_changes,
)
from curriculum_rl.train.collection import (
    ExperienceCollector,
    episode_statistics,
)
from curriculum_rl.train.evaluation import StageEvaluator
from curriculum_rl.train.learner import (
    ARCHITECTURE_KEYS,
    Learner,
    StageBest,
    find_starting_point,
)
from curriculum_rl.train.lifecycle import GracefulStop, Stopped, progress_bar, recorded_ending
from curriculum_rl.train.plots import curve_metrics, plot_learning_curve
from curriculum_rl.train.ppo import PPO, TrainingDivergedError, check_batch_shapes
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


def needs_acting_copies(device: torch.device) -> bool:
    """Whether collection and evaluation need CPU copies of the networks (a learner off the
    CPU; the envs and their policy calls stay on the CPU)."""
    return device.type != "cpu"


class Trainer:
    """One run. Use :func:`train`; the class keeps the loop's state and steps together."""

    def __init__(self, cfg: DictConfig, run_dir: str | Path) -> None:
        self.run = RunDir(run_dir)
        torch.set_num_threads(int(cfg.collector.torch_threads))
        self.plugin: TaskPlugin = load_task(cfg.task.name)
        self.env_config = resolve_env_config(self.plugin, cfg.task.get("env"))
        # The curriculum's stages come first: the env factory starts from a stage's params.
        self.curriculum = build_curriculum(self.plugin, cfg.curriculum, self.env_config)
        start = find_starting_point(cfg, self.run.root, self.curriculum)
        cfg, init_source = start.cfg, start.init_source
        self.resumed, self._resume_path = start.resumed, start.resume_path
        self._skipped_checkpoints = start.skipped
        self.cfg = cfg
        self.base_algo = to_container(cfg.algo)
        self._check_shapes(self.curriculum.algo_settings(self.base_algo))
        self.counters = Counters()
        _seed(int(cfg.seed))
        # 1. env factory (a probe env tells the networks' sizes)
        self.env_factory = EnvFactory(
            self.plugin.env_type, self.curriculum.stage.params, self.env_config
        )
        probe = self.env_factory(1, 0)
        obs_dim, act_dim = probe.observation_size, probe.action_size
        probe.close()
        # 2. networks: the learner's on `device`; envs, collection and evaluation on the CPU
        # with acting copies of the networks, synced after every update.
        self.device = torch.device(str(cfg.get("device", "cpu")))
        self.actor, self.critic = (m.to(self.device) for m in build_networks(cfg, obs_dim, act_dim))
        if needs_acting_copies(self.device):
            self.acting = build_networks(cfg, obs_dim, act_dim)
        else:
            self.acting = (self.actor, self.critic)
        self.obs_norm = self.actor.trunk.obs_norm
        # 3. GAE, loss and optimizer; reward scaling
        self.ppo = PPO(self.actor, self.critic, self.curriculum.algo_settings(self.base_algo))
        self.reward_scaler = RewardScaler(
            int(cfg.collector.num_envs), float(cfg.algo.gamma), clip=float(cfg.algo.reward_clip)
        )
        self.learner = Learner(self.actor, self.critic, self.ppo, self.reward_scaler)
        # The current stage's best evaluated learner state, for the next stage's hand-off.
        self.stage_best = StageBest(_higher_is_better(self.plugin))
        self._init_event: dict[str, Any] | None = None
        if self.resumed is not None:
            self._restore(self.resumed)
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
            handoff=str(cfg.curriculum.get("handoff", "best")),
        )
        self._kept_checkpoints: set[Path] = set()
        self.last_metrics: dict[str, float] = {}
        self.versions = library_versions()
        self._collector: ExperienceCollector | None = None
        self._evaluator: StageEvaluator | None = None
        self.logger: MetricsLogger | None = None
        self._sync_policy()  # the acting copies start from the restored / initial weights

    # -------------------------------------------------------------------- the loop
    def run_training(self) -> TrainResult:
        cfg, c = self.cfg, self.counters
        self._write_config()
        # 4. collector (a resumed run restarts its episodes: the env seed depends on where it
        # resumes, so a resumed run is reproducible from its checkpoint)
        self._collector = ExperienceCollector(
            self.env_factory,
            CollectorPolicy(*self.acting),
            num_envs=int(cfg.collector.num_envs),
            workers=int(cfg.collector.workers),
            rollout_length=int(cfg.collector.rollout_length),
            seed=int(cfg.seed) + 7919 * c.iterations,
            recurrent_state=recurrent_state_spec(self.actor, self.critic),
            params_version=self.curriculum.index,
            fault_dir=self.run.root / "faults",
        )
        # 5. logger
        resumed_at = None if self.resumed is None else c.frames  # later rows are collected again
        keep = curve_metrics(self.plugin.primary_metric)
        self.logger = MetricsLogger.for_run(self.run, cfg.logger, keep, c.wall_time_s, resumed_at)
        self._log_start()
        # 6. curriculum: bring the envs and PPO to the current stage
        reason = "run start" if self.resumed is None else "resume"
        self._enter_stage(
            self.transition.plan(self.curriculum, self.base_algo, c.frames, reason, False)
        )
        progress = progress_bar(cfg, c.frames)
        outcome = Outcome.STAYED
        try:
            with recorded_ending(self.run, c):
                with GracefulStop() as stop:
                    while c.frames < int(cfg.total_frames) and outcome is not Outcome.FINISHED:
                        batch = self._collect(int(self.ppo.settings["steps_per_env"]), stop)
                        if batch is not None:
                            metrics = self._learn(batch)
                            if int(cfg.eval.every_frames) > 0 and (
                                c.frames - c.last_eval_frame >= int(cfg.eval.every_frames)
                            ):
                                outcome = self._evaluate_and_observe(metrics)
                            self.logger.log(metrics, c.frames)
                            if c.frames - c.last_ckpt_frame >= int(cfg.checkpoint.every_frames):
                                self._write_checkpoint()
                                self._plot()
                            progress.update(batch.numel())
                            progress.set_postfix_str(self._postfix(), refresh=False)
                        if stop.requested:  # consistent between iterations: save it
                            self._stop_with_checkpoint(stop)
                if int(cfg.eval.every_frames) > 0 and c.last_eval_frame < c.frames:
                    metrics = {}
                    self._evaluate_and_observe(metrics)
                    self.logger.log(metrics, c.frames)
                self._write_checkpoint()
                self.run.event(
                    "end",
                    frames=c.frames,
                    stage=self.curriculum.index,
                    curriculum_mastered=self.curriculum.mastered_last,
                )
        finally:
            progress.close()
            self._shutdown()
        stage = self.curriculum.stage.name
        return TrainResult(
            self.run.root,
            c.frames,
            self.curriculum.index,
            stage,
            self.curriculum.mastered_last,
            self.last_metrics,
        )

    # ------------------------------------------------------------- loop steps
    def _collect(self, steps_per_env: int, stop: Any = None) -> Any:
        """One PPO batch, rollout by rollout; ``None`` if ``stop`` is requested before it is
        complete (a long batch, e.g. 4096 steps per env, must not outlast a preemption's
        warning time: the partial batch is dropped and the run checkpoints at once)."""
        t0 = time.perf_counter()
        rollout = int(self.cfg.collector.rollout_length)
        parts = []
        for _ in range(steps_per_env // rollout):
            if parts and stop is not None and stop.requested:
                return None
            parts.append(self._collector.next_batch())
        self._collect_seconds = time.perf_counter() - t0
        return parts[0] if len(parts) == 1 else torch.cat(parts, dim=1)

    def _learn(self, batch: Any) -> dict[str, float]:
        """Count the batch, scale its rewards, compute advantages, update; its metrics."""
        cfg, c = self.cfg, self.counters
        obs = batch.get("observation")
        if (
            not torch.isfinite(obs).all()
            or not torch.isfinite(batch.get(("next", "observation"))).all()
        ):
            raise TrainingDivergedError("non-finite observation from the env")
        frames = batch.numel()
        c.frames += frames
        c.frames_in_stage += int((batch.get("params_version") == self.curriculum.index).sum())
        c.iterations += 1
        metrics = episode_statistics(batch, self.curriculum.index)
        reward = batch.get(("next", "reward"))
        if bool(cfg.algo.normalize_rewards):
            done = batch.get(("next", "done")).squeeze(-1)
            scaled = self.reward_scaler.scale_batch(reward.squeeze(-1), done).unsqueeze(-1)
            batch.set(("next", "reward"), scaled)
        t0 = time.perf_counter()
        if batch.device != self.device:
            batch = batch.to(self.device)
        self.ppo.compute_advantages(batch)
        metrics.update(self.ppo.update(batch))
        if bool(cfg.algo.normalize_observations):
            self.obs_norm.update(obs.to(self.device))
        self._sync_policy()
        t_collect, t_update = self._collect_seconds, time.perf_counter() - t0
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
        return metrics

    def _evaluate_and_observe(self, metrics: dict[str, float]) -> Outcome:
        """Evaluate (the current stage and the final task), let the curriculum decide, carry
        out a promotion; adds the metrics to ``metrics``."""
        c = self.counters
        c.last_eval_frame = c.frames
        if self._evaluator is None:  # made at the first evaluation
            self._evaluator = StageEvaluator(self.plugin, self.env_config, self.cfg.eval)
        eval_metrics = self._evaluator.evaluate(self.acting[0], self.curriculum)
        metrics.update(eval_metrics)
        self.last_metrics = eval_metrics
        if not self.curriculum.is_last:  # the stage's best evaluation, for the hand-off
            key = f"eval/{self.plugin.primary_metric}"
            self.stage_best.observe(
                self.learner, self.curriculum.index, c.frames, key, eval_metrics.get(key)
            )
        decision = self.curriculum.observe(metrics, c.frames_in_stage, c.frames)
        metrics["curriculum/promoted"] = float(decision.outcome is Outcome.PROMOTED)
        if decision.outcome is Outcome.PROMOTED:
            c.frames_in_stage = 0
            why = decision.decision
            self.run.event(
                "stage_end",
                stage=decision.from_stage,
                frames=c.frames,
                reason=why.reason,
                metric=why.metric,
                value=why.value,
            )
            self._enter_stage(
                self.transition.plan(self.curriculum, self.base_algo, c.frames, why.reason)
            )
            metrics["curriculum/stage"] = float(self.curriculum.index)
            metrics["curriculum/frames_in_stage"] = 0.0
        elif decision.outcome in (Outcome.MASTERED, Outcome.FINISHED):
            self.run.event("curriculum_mastered", frames=c.frames, reason=decision.decision.reason)
        self.run.write_timeline(self.curriculum.timeline)
        self.run.event(
            "evaluation",
            frames=c.frames,
            stage=self.curriculum.index,
            progress=criterion_progress(self.curriculum.stage.criterion, c.frames_in_stage),
        )
        self._plot()
        return decision.outcome

    def _enter_stage(self, plan: TransitionPlan) -> None:
        """Carry out a transition plan, in the order its docstring gives."""
        handoff: dict[str, Any] = {}
        if plan.handoff is not None:
            last = self.last_metrics.get(f"eval/{self.plugin.primary_metric}")
            previous, frames = plan.stage - 1, self.counters.frames
            handoff = self.stage_best.hand_off(plan.handoff, self.learner, previous, frames, last)
            if handoff["handoff"] == "best":
                self._sync_policy()
            self.curriculum.record_handoff(
                handoff["handoff"], handoff.get("handoff_frame"), handoff.get("handoff_value")
            )
        self._collector.set_params(plan.params, plan.stage)
        self._check_shapes(plan.algo)
        self.ppo.apply_settings(plan.algo)
        if plan.reset_optimizer:
            self.ppo.reset_optimizer()
        if plan.reset_normalizer:
            self.obs_norm.reset_statistics()
            self.reward_scaler.reset_statistics()
            self._sync_policy()
        self.run.event("stage_start", **plan.event, **handoff)
        if plan.checkpoint:
            path = self._write_checkpoint()
            self._kept_checkpoints.add(path)
            self.run.event("checkpoint", path=str(path), reason=plan.checkpoint_reason)

    def _stop_with_checkpoint(self, stop: GracefulStop) -> None:
        path = self._write_checkpoint()
        self.run.event(
            "interrupted", frames=self.counters.frames, signal=stop.requested, checkpoint=str(path)
        )
        stop.chain()
        raise Stopped

    # ----------------------------------------------------------------- set-up
    def _check_shapes(self, settings: Mapping[str, Any]) -> None:
        c = self.cfg.collector
        check_batch_shapes(settings, int(c.num_envs), int(c.rollout_length))

    def _restore(self, state: TrainingState) -> None:
        self.actor.load_state_dict(state.actor)
        self.critic.load_state_dict(state.critic)
        self.curriculum.load_state_dict(state.curriculum)
        self.ppo.apply_settings(self.curriculum.algo_settings(self.base_algo))
        self.ppo.load_state_dict(state.optimizer)
        # Episodes restart on resume, so their running returns start from zero, for whatever
        # env count this run has (another machine, another worker layout).
        self.learner.load_reward_statistics(state.reward_scaler)
        self.counters = Counters(**asdict(state.counters))
        self.stage_best.state = state.stage_best
        set_rng_state(state.rng)

    def _write_config(self) -> None:
        resumed = self.resumed is not None
        name = f"config.resumed_{self.counters.frames}.yaml" if resumed else "config.yaml"
        (self.run.root / name).write_text(OmegaConf.to_yaml(self.cfg, resolve=True))

    def _log_start(self) -> None:
        """The start/resume (and init_from) events, versions.json and the timeline."""
        resumed = self.resumed is not None
        extra: dict[str, Any] = {}
        if resumed:
            extra["checkpoint"] = str(self._resume_path)
        if self._skipped_checkpoints:
            extra["skipped_unreadable"] = self._skipped_checkpoints
        self.run.event(
            "resume" if resumed else "start",
            frames=self.counters.frames,
            stage=self.curriculum.index,
            task=self.plugin.name,
            **extra,
        )
        if self._init_event is not None:
            self.run.event("init_from", **self._init_event)
        (self.run.root / "versions.json").write_text(json.dumps(self.versions, indent=2) + "\n")
        changed = version_changes(self.resumed.versions, self.versions) if resumed else {}
        if changed:
            text = ", ".join(f"{k} {a} -> {b}" for k, (a, b) in changed.items())
            log.warning("resuming with other versions than the checkpoint's: %s", text)
            self.run.event("versions_changed", changes=changed)
        self.run.write_timeline(self.curriculum.timeline)

    # --------------------------------------------------------------- utilities
    def _sync_policy(self) -> None:
        """The learner's weights and normaliser to the acting copies and the env workers."""
        actor, critic = self.acting
        if actor is not self.actor:
            actor.load_state_dict(self.actor.state_dict())
            critic.load_state_dict(self.critic.state_dict())
        if self._collector is not None:
            self._collector.sync_policy()

    def _write_checkpoint(self) -> Path:
        self.counters.wall_time_s = self.logger.elapsed()
        state = TrainingState(
            task=self.plugin.name,
            obs_dim=self.actor.trunk.lstm.input_size,
            act_dim=self.actor.head.mean.out_features,
            config=OmegaConf.to_container(self.cfg, resolve=True),
            actor=self.actor.state_dict(),
            critic=self.critic.state_dict(),
            optimizer=self.ppo.state_dict(),
            reward_scaler=self.reward_scaler.state_dict(),
            curriculum=self.curriculum.state_dict(),
            counters=Counters(**asdict(self.counters)),
            rng=rng_state(),
            versions=self.versions,
            stage_best=self.stage_best.state,
        )
        path = save_checkpoint(checkpoint_path(self.run.checkpoints, self.counters.frames), state)
        self.counters.last_ckpt_frame = self.counters.frames
        keep_last = int(self.cfg.checkpoint.keep_last)
        prune_checkpoints(self.run.checkpoints, keep_last, self._kept_checkpoints | {path})
        return path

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
        if getattr(self, "ppo", None) is not None:
            self.ppo.close()
        if self._collector is not None:
            self._collector.shutdown()
        if self._evaluator is not None:
            self._evaluator.close()
        if self.logger is not None:
            self.logger.close()
        if self.cfg.logger.plot and self.run.metrics.exists():
            try:
                self._plot()
            except Exception as exc:  # a figure must never cost the run's results
                self.run.event("plot_failed", message=str(exc))


def _seed(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


def _higher_is_better(plugin: TaskPlugin) -> bool:
    spec = next((m for m in plugin.metrics if m.name == plugin.primary_metric), None)
    return spec is None or spec.higher_is_better


def train(cfg: DictConfig, run_dir: str | Path) -> TrainResult:
    """Train ``cfg`` in ``run_dir`` (resuming from ``cfg.resume`` if set); the config is
    checked first (:func:`~curriculum_rl.config.validate.validate_config`)."""
    from curriculum_rl.config.validate import validate_config

    validate_config(cfg)
    return Trainer(cfg, run_dir).run_training()
