"""``curriculum-rl status <run dir>``: where a running or finished run stands, and why.

Read from the run directory alone: its latest readable checkpoint (stage, frames, the promotion
criterion's state, so its progress is exactly what the run will decide on), ``metrics.csv``
(the latest evaluation, which may be newer than the checkpoint), ``events.jsonl`` (how it last
ended or what it last did) and the curriculum timeline.
"""

from __future__ import annotations

import math
from pathlib import Path

from curriculum_rl.curriculum.criteria import criterion_progress
from curriculum_rl.train.checkpoint import (
    CheckpointError,
    load_checkpoint_context,
    load_newest_readable,
)
from curriculum_rl.train.run_dir import load_events, read_metrics


def _duration(seconds: float) -> str:
    return f"{seconds / 3600:.2f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


def _latest_eval(run: Path, primary: str) -> tuple[int, list[str]] | None:
    if not (run / "metrics.csv").is_file():
        return None
    series = read_metrics(run / "metrics.csv")
    key = f"eval/{primary}"
    if key not in series:
        return None
    frame = series[key][-1][0]
    parts = []
    for name in (key, "eval/episode_length", "eval/episode_return"):
        values = dict(series.get(name, []))
        if frame in values:
            sem = dict(series.get(f"{name}_sem", [])).get(frame)
            spread = f" ± {sem:.3g}" if sem is not None and math.isfinite(sem) else ""
            parts.append(f"{name} {values[frame]:.4g}{spread}")
    return frame, parts


def run_status(run_dir: str | Path) -> str:
    """The status text of a run directory (raises ``CheckpointError`` without a checkpoint)."""
    run = Path(run_dir).expanduser()
    checkpoints = run / "checkpoints"
    if not checkpoints.is_dir():
        raise CheckpointError(f"{run} is not a run directory with checkpoints/")
    path, _, _ = load_newest_readable(checkpoints)
    ctx = load_checkpoint_context(path)
    cur, counters = ctx.curriculum, ctx.state.counters
    stage = cur.stage
    lines = [
        f"run {run}: task {ctx.task}, curriculum {ctx.state.config['curriculum']['name']} "
        f"({len(cur.stages)} stages)",
        f"checkpoint {path.name}: {counters.frames:,} frames, "
        f"{_duration(counters.wall_time_s)} of training",
        f"stage {cur.index} {stage.name}: {counters.frames_in_stage:,} frames in the stage",
    ]
    if cur.mastered_last:
        then = "the run stopped" if cur.after_last == "stop" else "training on to total_frames"
        lines.append(f"the last stage is mastered; {then}")
    else:
        lines.append(f"promotion: {criterion_progress(stage.criterion, counters.frames_in_stage)}")
        lines.append(f"  (when {stage.criterion.describe()})")
    latest = _latest_eval(run, ctx.plugin.primary_metric)
    if latest is not None:
        frame, parts = latest
        lines.append(f"latest evaluation at {frame:,} frames: " + ", ".join(parts))
    if (run / "events.jsonl").is_file():
        events = load_events(run / "events.jsonl")
        if events:
            last = events[-1]
            lines.append(f"last event: {last['event']} at {last.get('frames', '?')} frames")
    lines.append("timeline:")
    for record in cur.timeline:
        end = "running" if record.end_frame is None else f"{record.end_frame:,}"
        why = f" ({record.reason})" if record.reason else ""
        lines.append(
            f"  {record.index:>3} {record.name:<28} {record.start_frame:>12,} -> {end}{why}"
        )
    return "\n".join(lines)
