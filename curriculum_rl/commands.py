"""What each ``mode`` of the CLI does: ``show``, ``train`` and ``eval``."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from curriculum_rl.build import (
    ConfigError,
    build_curriculum,
    resolve_env_config,
    resolve_variant,
    to_container,
)
from curriculum_rl.curriculum.table import format_stage_table
from curriculum_rl.registry import load_task


def show(cfg: DictConfig) -> str:
    """Print (and return) the resolved stage table of ``task`` × ``curriculum``."""
    plugin = load_task(cfg.task.name)
    env_config = resolve_env_config(plugin, cfg.task.get("env"))
    curriculum = build_curriculum(plugin, cfg.curriculum, env_config)
    name = plugin.default_curriculum if cfg.curriculum.name == "default" else cfg.curriculum.name
    header = (
        f"task {plugin.name} · curriculum {name} · {len(curriculum.stages)} stages · "
        f"after the last stage: {curriculum.after_last}"
    )
    text = f"{header}\n\n{format_stage_table(curriculum.stages)}"
    print(text)
    return text


def train_command(cfg: DictConfig, run_dir: Path) -> Any:
    """Train, then print where the run ended."""
    from curriculum_rl.train.trainer import train

    result = train(cfg, run_dir)
    print(
        f"run {result.run_dir}: {result.frames} frames, stage {result.stage} "
        f"({result.stage_name}), curriculum finished: {result.curriculum_finished}"
    )
    return result


def load_policy(checkpoint: str | Path) -> tuple[Path, dict[str, Any], Any, Any]:
    """The actor (and critic) of a checkpoint, rebuilt from the config saved in it."""
    from curriculum_rl.train.checkpoint import load_checkpoint
    from curriculum_rl.train.trainer import build_networks

    path, payload = load_checkpoint(checkpoint)
    saved = OmegaConf.create(payload["config"])
    obs_dim = int(payload["task"]["obs_dim"])
    act_dim = int(payload["actor"]["head.mean.bias"].shape[0])
    actor, critic = build_networks(saved, obs_dim, act_dim)
    actor.load_state_dict(payload["actor"])
    critic.load_state_dict(payload["critic"])
    actor.eval()
    critic.eval()
    return path, payload, actor, critic


@dataclass
class CheckpointContext:
    """A checkpoint with what it takes to run its policy on its task again.

    Attributes:
        path: the checkpoint file.
        payload: its contents (``payload["config"]`` is the run's resolved config).
        actor, critic: the rebuilt networks (eval mode).
        plugin: the task plugin the run trained on.
        env_config: the run's env config (``task.env`` applied).
        curriculum: the run's curriculum, restored to the checkpoint's state.
    """

    path: Path
    payload: dict[str, Any]
    actor: Any
    critic: Any
    plugin: Any
    env_config: Any
    curriculum: Any

    @property
    def task(self) -> str:
        return str(self.payload["config"]["task"]["name"])

    def variant(self, on: str) -> tuple[str, Any]:
        """``(label, params)`` of a variant, stage name or index, ``current`` or ``last``."""
        return resolve_variant(self.plugin, self.curriculum, str(on))

    def make_env(self, num_envs: int, params: Any, seed: int) -> Any:
        """A fresh env of the task with the run's env config."""
        return self.plugin.make_env(int(num_envs), params, self.env_config, int(seed))


def load_checkpoint_context(checkpoint: str | Path) -> CheckpointContext:
    """Load a checkpoint (file or run directory) with its policy, task, env config, curriculum."""
    path, payload, actor, critic = load_policy(checkpoint)
    saved = OmegaConf.create(payload["config"])
    plugin = load_task(saved.task.name)
    env_config = resolve_env_config(plugin, saved.task.get("env"))
    curriculum = build_curriculum(plugin, saved.curriculum, env_config)
    curriculum.load_state_dict(payload["curriculum"])
    return CheckpointContext(path, payload, actor, critic, plugin, env_config, curriculum)


def evaluate_command(cfg: DictConfig, run_dir: Path) -> dict[str, float]:
    """Evaluate a checkpoint on a variant; print mean ± SEM overall and per condition."""
    from curriculum_rl.train.evaluation import EvalResult, run_episodes

    e = cfg.evaluate
    target = e.checkpoint or cfg.get("resume")
    if not target:
        raise ConfigError("mode=eval needs evaluate.checkpoint=<checkpoint file or run directory>")
    ctx = load_checkpoint_context(target)
    path, actor, plugin, env_config = ctx.path, ctx.actor, ctx.plugin, ctx.env_config
    if ctx.task != cfg.task.name:
        raise ConfigError(
            f"checkpoint {path} was trained on task {ctx.task!r}, not {cfg.task.name!r}"
        )
    label, params = ctx.variant(str(e.on))
    env = ctx.make_env(int(e.num_envs), params, int(e.seed))
    torch.set_num_threads(1)
    try:
        env.set_params(params)
        stats = run_episodes(env, actor, int(e.episodes), int(e.seed))
    finally:
        env.close()
    result = EvalResult(stats, plugin.condition_names)
    summary = result.summary("")
    out_dir = Path(e.out_dir) if e.out_dir else path.parent.parent / "eval" / label
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(
        json.dumps(
            {
                "checkpoint": str(path),
                "on": label,
                "episodes": len(stats["episode_length"]),
                "metrics": summary,
            },
            indent=2,
        )
    )
    _write_episodes_csv(out_dir / "episodes.csv", stats)
    print(_format_summary(plugin, label, path, summary, len(stats["episode_length"])))
    if e.video:
        video = record_video(
            plugin, actor, params, env_config, int(e.seed), out_dir / "episode.mp4"
        )
        print(f"video: {video}")
    print(f"results: {out_dir}")
    return summary


def _write_episodes_csv(path: Path, stats: dict[str, np.ndarray]) -> None:
    keys = list(stats)
    rows = np.stack([stats[k] for k in keys], axis=1)
    header = ",".join(["episode", *keys])
    lines = [header] + [
        ",".join([str(i), *(f"{v:.6g}" for v in row)]) for i, row in enumerate(rows)
    ]
    path.write_text("\n".join(lines) + "\n")


def _format_summary(plugin: Any, label: str, path: Path, summary: dict[str, float], n: int) -> str:
    lines = [f"{plugin.name} on {label}: {n} episodes, checkpoint {path}"]
    names = [m.name for m in plugin.metrics] + ["episode_length", "episode_return"]
    for name in names:
        if name in summary:
            lines.append(
                f"  {name:<18} {summary[name]:.4f} "
                f"± {summary.get(name + '_sem', float('nan')):.4f} (SEM)"
            )
    for cname in plugin.condition_names:
        key = f"{cname}/{plugin.primary_metric}"
        if key in summary:
            lines.append(
                f"  {cname:<6} {plugin.primary_metric} {summary[key]:.4f} "
                f"({int(summary[cname + '/episodes'])} episodes)"
            )
    return "\n".join(lines)


def record_video(
    plugin: Any, actor: Any, params: Any, env_config: Any, seed: int, out: Path
) -> Path:
    """Render one deterministic episode to a video (MP4, or GIF where no ffmpeg can run; see
    :mod:`curriculum_rl.video`)."""
    from curriculum_rl.envs.rendering import close_all_renderers
    from curriculum_rl.train.evaluation import run_episodes
    from curriculum_rl.video import video_fps, write_video

    if plugin.render is None:
        raise ConfigError(f"task {plugin.name!r} has no renderer; evaluate.video is unavailable")
    env = plugin.make_env(1, params, env_config, seed)
    frames: list[np.ndarray] = []
    try:
        env.set_params(params)
        run_episodes(env, actor, 1, seed, on_step=lambda _: frames.append(plugin.render(env, 0)))
        fps = video_fps(env)
    finally:
        close_all_renderers()  # while the GL context still exists (not at interpreter exit)
        env.close()
    return write_video(frames, out, fps)


__all__ = [
    "CheckpointContext",
    "evaluate_command",
    "load_checkpoint_context",
    "load_policy",
    "record_video",
    "show",
    "to_container",
    "train_command",
]
