"""Rollout datasets from a checkpoint: run its policy deterministically and record every step.

:func:`record_rollouts` runs the checkpoint's mean action on one or more task variants (a
:mod:`preset <curriculum_rl.analysis.presets>` or ``on=``) with the evaluation loop
(:func:`curriculum_rl.train.evaluation.iter_policy_steps`: lockstep over ``num_envs`` envs,
re-seeded per part), and streams each finished episode to a :class:`RolloutWriter` file. Only
the running episodes of the ``num_envs`` envs are held in memory.

Per-step fields (``[T, ...]`` per episode):

=================  ========================================================================
``observation``    the policy's input at the step (before normalisation)
``action``         the policy's mean action (before clipping and the task's action mapping)
``action_applied`` what the env received, only when recording with an ``action_transform``
``reward``         the step's reward
``lstm_h/lstm_c``  the LSTM hidden / cell state after the step (``[layers * H]``, layer-major)
``lstm_out``       the LSTM's output (its last layer's ``h``)
``layer_<i>``      the output of hidden layer ``i`` of the MLP (after its activation), 1-based
env fields         ``env.step_record()`` if the env implements it: e.g. ``qpos``, ``qvel``,
                   ``ctrl`` (after the muscle mapping), ``muscle_act``, ``reward/<term>``
=================  ========================================================================

Per-episode fields: ``variant`` (the part's variant), ``env_index``, ``terminated``, the episode
statistics of ``StepResult.episode`` at the episode's end (``episode_return``, ``episode_length``,
``unstable``, the task's metrics), ``condition`` (name) and ``condition_index`` for tasks with
conditions, and everything ``env.episode_record()`` returns, read before the env resets (a
numeric ``condition`` there is an index into the plugin's ``condition_names``).

File attributes (``RolloutDataset.attrs``): ``task``, ``checkpoint``, ``variant``, ``seed``, and
``preset``, ``parts``, ``num_envs``, ``control_dt``, ``condition_names``, ``primary_metric``,
``metrics``, ``step_record_fields``, ``episode_record_fields``, ``layers``, ``frames``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.activations import layer_names, verified_policy_layers
from curriculum_rl.analysis.presets import Preset, preset_from_variants, resolve_preset
from curriculum_rl.analysis.writer import RolloutWriter
from curriculum_rl.envs.batched import CONDITION, episode_keys

DEFAULT_EPISODES = 100


def control_dt(env: Any) -> float | None:
    """The env's control period in seconds, if it exposes one (``control_dt`` or ``dt``)."""
    for holder in (env, getattr(env, "config", None)):
        for name in ("control_dt", "dt"):
            value = getattr(holder, name, None)
            if isinstance(value, int | float) and value > 0:
                return float(value)
    return None


class _RunningEpisodes:
    """Per-env buffers ``[N, capacity, ...]`` of the running episodes' per-step fields."""

    def __init__(self, num_envs: int, capacity: int) -> None:
        self.n = num_envs
        self.capacity = max(1, int(capacity))
        self.t = np.zeros(num_envs, dtype=np.int64)
        self.arrays: dict[str, np.ndarray] = {}

    def add(self, fields: dict[str, np.ndarray]) -> None:
        if self.t.max() >= self.capacity:
            self.capacity *= 2
            for k, buf in self.arrays.items():
                grown = np.empty((self.n, self.capacity, *buf.shape[2:]), buf.dtype)
                grown[:, : buf.shape[1]] = buf
                self.arrays[k] = grown
        rows = np.arange(self.n)
        for k, v in fields.items():
            buf = self.arrays.get(k)
            if buf is None:
                buf = np.empty((self.n, self.capacity, *v.shape[1:]), v.dtype)
                self.arrays[k] = buf
            buf[rows, self.t] = v
        self.t += 1

    def take(self, i: int) -> dict[str, np.ndarray]:
        return {k: buf[i, : self.t[i]] for k, buf in self.arrays.items()}

    def clear(self, mask: np.ndarray) -> None:
        self.t[mask] = 0


def _per_env(name: str, value: Any, n: int, source: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim == 0 or arr.shape[0] != n:
        raise ValueError(f"{source}()[{name!r}] has shape {arr.shape}; expected [{n}, ...]")
    return arr


def _condition_fields(value: Any, names: Sequence[str]) -> dict[str, Any]:
    arr = np.asarray(value)
    if arr.dtype.kind in "USO":
        return {"condition": str(value)}
    index = int(arr)
    if names and 0 <= index < len(names):
        return {"condition": str(names[index]), "condition_index": index}
    return {"condition": str(index), "condition_index": index}


@dataclass
class RecordingResult:
    """What :func:`record_rollouts` wrote.

    Attributes:
        path: the dataset.
        task: the checkpoint's task.
        preset: the parts recorded.
        n_episodes, n_steps: sizes.
        step_fields, episode_fields: the recorded fields.
        metrics: per variant, ``{metric: (mean, sem)}`` of the episode statistics.
    """

    path: Path
    task: str
    preset: Preset
    n_episodes: int
    n_steps: int
    step_fields: list[str]
    episode_fields: list[str]
    metrics: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)
    primary_metric: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": str(self.path),
            "task": self.task,
            "preset": self.preset.to_dict(),
            "n_episodes": self.n_episodes,
            "n_steps": self.n_steps,
            "step_fields": self.step_fields,
            "episode_fields": self.episode_fields,
            "metrics": {
                v: {k: {"mean": m, "sem": s} for k, (m, s) in ms.items()}
                for v, ms in self.metrics.items()
            },
        }

    def summary_lines(self, primary: str | None = None) -> list[str]:
        primary = primary or self.primary_metric
        lines = [
            f"recorded {self.n_episodes} episodes ({self.n_steps} steps) of {self.task} "
            f"[{', '.join(f'{n} x {v}' for v, n in self.preset.parts)}] -> {self.path}"
        ]
        for variant, ms in self.metrics.items():
            shown = [primary] if primary in ms else list(ms)[:3]
            text = ", ".join(f"{k} {ms[k][0]:.3f} ± {ms[k][1]:.3f}" for k in shown)
            lines.append(f"  {variant}: {text}")
        return lines


def _stats(values: list[float]) -> tuple[float, float]:
    arr = np.asarray(values, dtype=np.float64)
    sem = float(arr.std(ddof=1) / math.sqrt(arr.size)) if arr.size > 1 else float("nan")
    return float(arr.mean()), sem


def checkpoint_context(checkpoint: Any) -> Any:
    """A ``CheckpointContext`` from a checkpoint file or run directory (or pass one through)."""
    from curriculum_rl.train.checkpoint import CheckpointContext, load_checkpoint_context

    if isinstance(checkpoint, CheckpointContext):
        return checkpoint
    return load_checkpoint_context(checkpoint)


def plan(
    ctx: Any,
    *,
    preset: str | Preset | None = None,
    on: str | Sequence[str] | None = None,
    episodes: int | None = None,
) -> Preset:
    """The parts to record: a named preset (``episodes`` overrides each part's count) or
    ``episodes`` (default 100) of each variant of ``on``."""
    if preset is not None and on is not None:
        raise ValueError("pass a preset or on=, not both")
    if isinstance(preset, Preset):
        return preset.with_episodes(episodes)
    if preset is not None:
        return resolve_preset(ctx.plugin, preset, ctx.curriculum).with_episodes(episodes)
    if on is None:
        raise ValueError("say what to record: preset=<name> or on=<variant[,variant...]>")
    return preset_from_variants(on, DEFAULT_EPISODES if episodes is None else episodes)


def _episode_values(
    step: Any,
    i: int,
    variant: str,
    stat_keys: Sequence[str],
    names: Sequence[str],
    task_params: dict[str, np.ndarray],
) -> dict[str, Any]:
    """The per-episode fields of env ``i``'s episode that ended at ``step``."""
    ep = step.result.episode
    values: dict[str, Any] = {
        "variant": variant,
        "env_index": int(i),
        "terminated": bool(step.result.terminated[i]),
    }
    values.update({k: float(ep[k][i]) for k in stat_keys})
    values["episode_length"] = int(ep["episode_length"][i])
    if CONDITION in ep and names:
        values.update(_condition_fields(ep[CONDITION][i], names))
    for k, v in task_params.items():
        values.update(_condition_fields(v[i], names) if k == CONDITION else {k: v[i]})
    return values


def record_rollouts(
    checkpoint: str | os.PathLike | Any,
    out_path: str | os.PathLike,
    *,
    on: str | Sequence[str] | None = None,
    episodes: int | None = None,
    preset: str | Preset | None = None,
    num_envs: int = 16,
    seed: int = 0,
    action_transform: Callable[[np.ndarray], np.ndarray] | None = None,
    overwrite: bool = False,
    on_episode: Callable[[int, int], None] | None = None,
    writer_kwargs: dict[str, Any] | None = None,
) -> RecordingResult:
    """Record a checkpoint's deterministic rollouts into a rollout dataset.

    Args:
        checkpoint: checkpoint file, run directory, or a loaded ``CheckpointContext``.
        out_path: the ``.h5`` file to write.
        on: variant(s) to record (``"a,b"`` or a list; stage names, ``last``... also work).
        episodes: episodes per variant (exact; default: the preset's counts, or 100).
        preset: a named preset of the task (see :mod:`curriculum_rl.analysis.presets`).
        num_envs: envs stepped in lockstep.
        seed: part ``i`` runs with env seed ``seed + i``.
        action_transform: applied to the policy's actions before the env (recorded as
            ``action_applied``), e.g. a CSI projector.
        overwrite: replace an existing file.
        on_episode: progress callback ``(episodes written, episodes planned)``.
        writer_kwargs: further :class:`RolloutWriter` options (compression, ...).
    """
    from curriculum_rl.analysis.reader import RolloutDataset
    from curriculum_rl.train.evaluation import episode_quotas, iter_policy_steps

    ctx = checkpoint_context(checkpoint)
    parts = plan(ctx, preset=preset, on=on, episodes=episodes)
    resolved = [ctx.variant(v) for v, _ in parts.parts]  # fails early on a bad variant
    plugin, actor, n = ctx.plugin, ctx.actor, int(num_envs)
    env = ctx.make_env(n, resolved[0][1], seed)
    names = tuple(getattr(env, "condition_names", ()) or plugin.condition_names)
    has_step_record = callable(getattr(env, "step_record", None))
    has_episode_record = callable(getattr(env, "episode_record", None))
    forward = verified_policy_layers(actor)
    metrics: dict[str, dict[str, list[float]]] = {}
    record_keys: dict[str, list[str]] = {"step": [], "episode": []}
    written = 0
    writer = None
    try:
        stat_keys = [k for k in episode_keys(env) if k != CONDITION]
        attrs = {
            "preset": parts.name,
            "parts": [
                {"variant": v, "label": label, "episodes": k, "seed": int(seed) + i}
                for i, ((v, k), (label, _)) in enumerate(zip(parts.parts, resolved, strict=True))
            ],
            "num_envs": n,
            "control_dt": control_dt(env),
            "condition_names": list(names),
            "primary_metric": plugin.primary_metric,
            "metrics": [m.name for m in plugin.metrics],
            "recordable": has_step_record,
            "layers": layer_names(actor),
            "frames": int(ctx.state.counters.frames),
        }
        writer = RolloutWriter(
            out_path,
            task=ctx.task,
            checkpoint=str(ctx.path),
            variant=",".join(v for v, _ in parts.parts),
            seed=seed,
            attrs=attrs,
            overwrite=overwrite,
            **(writer_kwargs or {}),
        )
        for part, ((variant, count), (_, params)) in enumerate(
            zip(parts.parts, resolved, strict=True)
        ):
            env.set_params(params)
            running = _RunningEpisodes(n, getattr(env, "max_episode_steps", 256))
            per_variant = metrics.setdefault(variant, {})
            quotas = episode_quotas(count, n, exact=True)
            for step in iter_policy_steps(
                env, actor, quotas, seed + part, action_transform, forward
            ):
                fields = {
                    "observation": step.observation,
                    "action": step.policy_action,
                    "reward": step.result.reward,
                    **step.layers,
                }
                if action_transform is not None:
                    fields["action_applied"] = np.asarray(step.action)
                if has_step_record:
                    extra = env.step_record()
                    record_keys["step"] = list(extra)
                    fields.update({k: _per_env(k, v, n, "step_record") for k, v in extra.items()})
                running.add(fields)
                if not step.counted.any():
                    running.clear(step.done)
                    continue
                task_params = {}
                if has_episode_record:
                    task_params = {
                        k: _per_env(k, v, n, "episode_record")
                        for k, v in env.episode_record().items()
                    }
                    record_keys["episode"] = list(task_params)
                for i in np.flatnonzero(step.counted):
                    values = _episode_values(step, i, variant, stat_keys, names, task_params)
                    for k in stat_keys:
                        per_variant.setdefault(k, []).append(values[k])
                    writer.append_episode(running.take(int(i)), values)
                    written += 1
                    if on_episode is not None:
                        on_episode(written, parts.episodes)
                running.clear(step.done)
        writer.update_attrs(
            {
                "step_record_fields": record_keys["step"],
                "episode_record_fields": record_keys["episode"],
            }
        )
    finally:
        if writer is not None:
            writer.close()
        env.close()
    with RolloutDataset(out_path) as ds:
        return RecordingResult(
            Path(out_path),
            ctx.task,
            parts,
            ds.n_episodes,
            ds.n_steps,
            ds.step_fields,
            ds.episode_fields,
            {v: {k: _stats(x) for k, x in ms.items()} for v, ms in metrics.items()},
            plugin.primary_metric,
        )
