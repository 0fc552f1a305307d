"""Typed configuration schemas (stored in Hydra's ConfigStore as ``config_schema`` by
:func:`curriculum_rl.config.registration.register_configs`).

Defaults follow the reference run's first curriculum step (the paper's Table 2, first column,
with the values that actually took effect in its code: learning rate 2.55673e-5, value-loss
coefficient 0.835671 and max-grad-norm 0.7 — the paper's table swaps the last two).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING

# algo.recurrent_core: the LSTM of the update (curriculum_rl/models/lstm_core.py).
RECURRENT_CORES = ("auto", "fused", "native")


@dataclass
class TaskConfig:
    """Which task, and its run-wide env options."""

    # Task name as registered in the `curriculum_rl.tasks` entry-point group.
    name: str = MISSING
    # Overrides of the task's env config dataclass (observation variant, action mapping, ...).
    env: dict[str, Any] = field(default_factory=dict)


@dataclass
class CurriculumConfig:
    """Which curriculum of the task, and how stages connect."""

    # Curriculum name among the task's curricula (`default` = the task's default one).
    name: str = "default"
    # Keyword arguments of the task's stage generator (thresholds, budgets, ...).
    params: dict[str, Any] = field(default_factory=dict)
    # Generator keyword arguments by curriculum name, applied on top of `params` only when that
    # curriculum runs: one sweep over curricula can give each its own thresholds or budgets
    # (`curriculum.params_for.sds.max_frames=...`). Checked for every curriculum named.
    params_for: dict[str, Any] = field(default_factory=dict)
    # Explicit stage entries (see curriculum_rl.curriculum.generators.stages_from_entries);
    # when given they replace the generator's stages.
    stages: list[Any] | None = None
    # After the last stage is mastered: `continue` training to total_frames, or `stop`.
    after_last: str = "continue"
    # Reset the optimizer state at every stage transition (the reference kept it).
    reset_optimizer: bool = False
    # Reset observation/reward normalisation at every transition (the reference kept it).
    reset_normalizer: bool = False
    # Weights a stage starts from: `best` = the previous stage's best evaluation (its weights,
    # normaliser, optimizer and reward-scaler state; the reference loaded each step's best
    # model), `current` = the weights at promotion.
    handoff: str = "best"
    # Stage a new run starts at (name or index; null = the first). Ignored on resume.
    start_stage: str | None = None


@dataclass
class AlgoConfig:
    """LSTM-PPO hyperparameters and network sizes (shared by actor and critic)."""

    # Adam learning rate (constant unless target_kl is set; then the highest it adapts to).
    lr: float = 2.55673e-5
    # Adapt the learning rate to each batch's mean approximate KL (null: a constant rate): /1.5
    # above 2x this, x1.5 below half of it, within [lr_min, lr].
    target_kl: float | None = None
    # The lowest rate target_kl adapts to.
    lr_min: float = 1.0e-6
    # Adam epsilon (SB3's default for PPO).
    adam_eps: float = 1e-5
    # Discount factor.
    gamma: float = 0.99
    # GAE lambda.
    gae_lambda: float = 0.9
    # PPO ratio clipping.
    clip_epsilon: float = 0.3
    # Entropy bonus coefficient.
    entropy_coeff: float = 3.62109e-6
    # Value-loss coefficient.
    critic_coeff: float = 0.835671
    # Gradient clipping (global norm over actor and critic).
    max_grad_norm: float = 0.7
    # Optimisation epochs per batch.
    epochs: int = 10
    # Steps per env in one PPO batch (batch = num_envs * steps_per_env frames); must be a
    # multiple of collector.rollout_length.
    steps_per_env: int = 128
    # Frames per minibatch (a whole number of sub-trajectories).
    minibatch_size: int = 32
    # Length of the sub-trajectories minibatches are made of (truncated BPTT window).
    sequence_length: int = 32
    # Normalise advantages per minibatch.
    normalize_advantage: bool = True
    # What one advantage normalisation covers: `minibatch` (all its frames) or `sequence` (each
    # sub-trajectory on its own, as in a minibatch of one sequence, Table 2's 32 frames).
    advantage_norm: str = "minibatch"
    # Threads of the PPO update: 2 runs the critic's loss and backward on a second thread beside
    # the actor's (separate networks: bit for bit the same gradients). The update runs while the
    # env workers and physics threads wait, so their core is free then; 1 for a machine with one
    # core per job.
    update_threads: int = 2
    # The LSTM of the update's sequence mode: `auto` the fused C++ core where it builds (a
    # compiler and ninja; faster than nn.LSTM at PPO's small minibatches, bench/README.md) and
    # nn.LSTM otherwise, `fused` that core or an error, `native` nn.LSTM (the same gradients to
    # float rounding; curriculum_rl/models/lstm_core.py).
    recurrent_core: str = "auto"
    # Running observation normalisation (clipped at obs_clip).
    normalize_observations: bool = True
    # Scale rewards by the running std of the discounted return (clipped at reward_clip).
    normalize_rewards: bool = True
    # Clip of normalised observations.
    obs_clip: float = 10.0
    # Clip of scaled rewards.
    reward_clip: float = 10.0
    # LSTM hidden size.
    lstm_hidden: int = 256
    # LSTM layers.
    lstm_layers: int = 1
    # MLP layer widths after the LSTM (ReLU).
    mlp_hidden: list[int] = field(default_factory=lambda: [256, 256])
    # Initial log standard deviation of the Gaussian policy.
    log_std_init: float = -2.0
    # Initial mean of the Gaussian policy (the bias of its mean layer, the same for every action):
    # 0 is the reference's; a negative value starts a muscle-driven policy with low excitation.
    action_mean_init: float = 0.0


@dataclass
class CollectorConfig:
    """How experience is collected."""

    # Parallel envs in total.
    num_envs: int = 16
    # Env worker processes: 1 = one batched env in the trainer process (TorchRL Collector);
    # >1 = MultiSyncCollector, each worker owning a batched env of num_envs/workers envs.
    workers: int = 1
    # Steps per env in one collector rollout.
    rollout_length: int = 128
    # Torch threads of the learner process (workers always use 1).
    torch_threads: int = 1


@dataclass
class EvalConfig:
    """Periodic deterministic evaluation on a dedicated env."""

    # Evaluate every this many frames (0 disables evaluation, and with it promotion).
    every_frames: int = 100_000
    # Episodes per evaluation.
    episodes: int = 20
    # Parallel eval envs (episodes are split evenly among them).
    num_envs: int = 10
    # Also evaluate on the curriculum's last stage, logged under eval/final/*.
    final_task: bool = False
    # Seed of the eval env, reused at every evaluation so evaluations are comparable.
    seed: int = 1_000_003


@dataclass
class LoggerConfig:
    """Where metrics go."""

    # `csv` (metrics.csv in the run directory, always written: the source of truth), or also
    # `tensorboard` (tb/), `wandb` (Weights & Biases) or `mlflow` (MLflow), through TorchRL's
    # loggers.
    backend: str = "csv"
    # W&B project / MLflow experiment name.
    project: str = "curriculum-rl"
    # W&B without a server: the run is kept under <run dir>/wandb (`wandb sync` uploads it).
    offline: bool = False
    # MLflow tracking URI (default: sqlite:///<run dir>/mlflow.db).
    tracking_uri: str | None = None
    # Console progress bar.
    progress: bool = True
    # Write learning_curve.png (eval metric vs frames, stage boundaries marked).
    plot: bool = True


@dataclass
class CheckpointConfig:
    """When checkpoints are written (always atomically)."""

    # Write a checkpoint every this many frames.
    every_frames: int = 1_000_000
    # Checkpoints kept besides the stage-transition ones (oldest deleted first).
    keep_last: int = 3
    # Write a checkpoint at every stage transition (kept).
    on_transition: bool = True


@dataclass
class EvaluateConfig:
    """Options of ``mode=eval``: evaluate a checkpoint on a task variant."""

    # Checkpoint file or run directory (its latest checkpoint); defaults to `resume`.
    checkpoint: str | None = None
    # What to evaluate on: a task variant (e.g. `P1`, `P2`), a stage name or index of the
    # checkpoint's curriculum, `current` (the checkpoint's stage) or `last` (the last stage).
    on: str = "current"
    # Episodes.
    episodes: int = 100
    # Parallel eval envs.
    num_envs: int = 10
    # Seed of the eval env.
    seed: int = 2_000_003
    # Also record a video of one episode (needs offscreen rendering, e.g. MUJOCO_GL=osmesa).
    video: bool = False
    # Where results go (default: <run dir>/eval/<on>/).
    out_dir: str | None = None


@dataclass
class Config:
    """A whole run."""

    task: TaskConfig = field(default_factory=TaskConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)
    # `train` runs; `show` prints the resolved stage table; `eval` evaluates a checkpoint.
    mode: str = "train"
    # Seed of everything (networks, envs, sampling).
    seed: int = 0
    # Frames to train for in total (all stages together).
    total_frames: int = 300_000_000
    # Run directory (defaults to Hydra's output directory).
    run_dir: str | None = None
    # Continue a run: a run directory (its latest checkpoint) or a checkpoint file; `auto`
    # continues run_dir if it holds a checkpoint and starts fresh otherwise (SLURM requeues).
    resume: str | None = None
    # Start a NEW run (frames 0, fresh counters) from a checkpoint file or run directory (its
    # latest checkpoint): its actor, critic (with the observation normaliser), reward-scaler
    # statistics and, where the shapes match, optimizer state; the network sizes (algo.lstm_*,
    # mlp_hidden, log_std_init) come from its config. Not with `resume` (with `resume=auto` a
    # run directory that holds a checkpoint is resumed instead).
    init_from: str | None = None
    # Torch device of the learner.
    device: str = "cpu"
    # Options of mode=eval.
    evaluate: EvaluateConfig = field(default_factory=EvaluateConfig)
