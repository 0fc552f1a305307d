"""Curricula against each other on one final task: the paper's Figure 1G for any task.

Takes the run directories of an ablation grid (a Hydra multirun's sweep folder, or run folders
named one by one), evaluates each run's latest checkpoint on the **final task** with one
evaluator (the same episodes, env seed and env count for every run; deterministic policy), and
writes

* a table, printed and as ``ablation.csv`` beside the figure: curriculum, seed, frames trained,
  stages entered, the frame of the first promotion, wall-clock, and the final-task primary
  metric (mean and SEM over the episodes);
* the figure: final-task metric per curriculum, one point per seed, the mean as a bar; beside
  it the runs' final-task learning curves from their own periodic evaluations (``eval/final/*``
  while an earlier stage trains, ``eval/*`` once the last stage does), one line per run, with
  each run's promotions marked.

The final task is each run's curriculum's last stage; the script refuses runs whose final tasks
(or env configs, or tasks) differ, since then the comparison would not be on equal terms.

Usage::

    curriculum-rl -m task=hand_pose curriculum=none,target_distance seed=0,1,2 total_frames=...
    python bench/ablation.py runs/multirun/<time> \\
        --out curriculum_rl_tasks/hand_pose/docs/ablation_hand_pose.png

Runs of one curriculum that differ on a config key (a second sweep with
``curriculum.handoff=current``, say) get bars of their own with ``--split-by curriculum.handoff``.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

DEFAULT_EPISODES = 100
DEFAULT_SEED = 2_000_003  # mode=eval's default evaluation seed


@dataclass
class RunResult:
    """One run of the grid, evaluated on the final task."""

    run: Path
    curriculum: str
    seed: int
    frames: int
    stages_entered: int
    first_promotion: int | None
    wall_clock_s: float
    metric: float
    metric_sem: float
    # The run's own final-task evaluations: (frames, value) pairs.
    curve: list[tuple[int, float]]
    # Frames at which it entered each later stage.
    promotions: list[int]


def final_task_curve(
    run: Path, metric: str, last_stage: int, timeline: list[dict[str, str]] | None = None
) -> list[tuple[int, float]]:
    """``eval/final/<metric>`` while an earlier stage trained, ``eval/<metric>`` while the last
    stage did (its evaluations are then on the final task); ``timeline``: the run's
    timeline.csv rows, if already read.

    The evaluation that promotes into the last stage is logged at the last stage's first frame
    but ran on the stage before, so only ``eval/<metric>`` rows after that frame count.
    """
    from curriculum_rl.train.run_dir import read_metrics

    series = read_metrics(run / "metrics.csv")
    points = dict(series.get(f"eval/final/{metric}", []))
    rows = _timeline(run) if timeline is None else timeline
    entered = [int(row["start_frame"]) for row in rows if int(row["index"]) == last_stage]
    if entered:
        for frames, value in series.get(f"eval/{metric}", []):
            if frames > entered[0]:
                points[frames] = value
    return sorted(points.items())


def find_runs(paths: list[Path]) -> list[Path]:
    """Run directories among ``paths`` (a run folder itself, or any folder holding runs)."""
    runs: list[Path] = []
    for path in paths:
        if (path / "checkpoints").is_dir():
            runs.append(path)
            continue
        found = sorted(p.parent for p in path.rglob("checkpoints") if p.is_dir())
        if not found:
            sys.exit(f"error: no run directory (with checkpoints/) under {path}")
        runs.extend(found)
    return runs


def _timeline(run: Path) -> list[dict[str, str]]:
    path = run / "timeline.csv"
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _wall_clock(run: Path) -> float:
    """Seconds the run trained (the last ``wall_time_s`` in its metrics.csv)."""
    last = 0.0
    with (run / "metrics.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            last = max(last, float(row["wall_time_s"]))
    return last


def split_labels(curricula: list[str], values: list[dict[str, Any]], keys: list[str]) -> list[str]:
    """Each run's label: its curriculum, and for every key of ``keys`` on which the run differs
    from the value most runs of the grid have, ``/<last part of the key>=<value>`` (e.g.
    ``sds/handoff=current`` among runs with the default ``best``)."""
    common = {}
    for key in keys:
        seen = [repr(v[key]) for v in values]
        common[key] = max(dict.fromkeys(seen), key=seen.count)
    return [
        name
        + "".join(
            f"/{key.rsplit('.', 1)[-1]}={v[key]}" for key in keys if repr(v[key]) != common[key]
        )
        for name, v in zip(curricula, values, strict=True)
    ]


def evaluate_grid(
    runs: list[Path],
    episodes: int,
    seed: int,
    num_envs: int,
    split_by: list[str] | None = None,
    metric: str | None = None,
) -> tuple[str, str, str, list[RunResult]]:
    """Evaluate every run's latest checkpoint on the common final task: ``(task, final stage
    name, metric, results)``, scored by ``metric`` (an episode statistic of the task; default
    its primary metric); runs are labelled by curriculum and, where they differ from most
    runs, by the config keys ``split_by`` (:func:`split_labels`)."""
    from omegaconf import OmegaConf

    from curriculum_rl.train.checkpoint import load_checkpoint_context
    from curriculum_rl.train.evaluation import EvalResult, run_episodes

    torch.set_num_threads(1)
    reference: tuple[str, Any, Any] | None = None
    final_name = ""
    results = []
    split_by = list(split_by or [])
    split_values: list[dict[str, Any]] = []
    for run in runs:
        ctx = load_checkpoint_context(run)
        name, params = ctx.variant("last")
        key = (ctx.task, params, ctx.env_config)
        if reference is None:
            reference, final_name = key, name
        elif key != reference:
            sys.exit(
                f"error: {run} has another final task, env config or task than {runs[0]} "
                f"(final stage {name!r} vs {final_name!r}): not comparable"
            )
        env = ctx.make_env(num_envs, params, seed)
        try:
            env.set_params(params)
            stats = run_episodes(env, ctx.actor, episodes, seed, exact=True)
        finally:
            env.close()
        summary = EvalResult(stats, ctx.plugin.condition_names).summary("")
        metric = metric or ctx.plugin.primary_metric
        if metric not in summary:
            known = sorted(k for k in summary if not k.endswith("_sem"))
            sys.exit(f"error: task {ctx.task!r} reports no metric {metric!r}; it has {known}")
        config = ctx.state.config
        saved = OmegaConf.create(config)
        split_values.append({key: OmegaConf.select(saved, key) for key in split_by})
        timeline = _timeline(run)
        results.append(
            RunResult(
                run=run,
                curriculum=str(config["curriculum"]["name"]),
                seed=int(config["seed"]),
                frames=int(ctx.state.counters.frames),
                stages_entered=len(timeline),
                first_promotion=int(timeline[1]["start_frame"]) if len(timeline) > 1 else None,
                wall_clock_s=_wall_clock(run),
                metric=summary[metric],
                metric_sem=summary[f"{metric}_sem"],
                curve=final_task_curve(run, metric, len(ctx.curriculum.stages) - 1, timeline),
                promotions=[int(row["start_frame"]) for row in timeline[1:]],
            )
        )
    assert reference is not None
    labels = split_labels([r.curriculum for r in results], split_values, split_by)
    for r, label in zip(results, labels, strict=True):
        r.curriculum = label
        print(f"  {r.curriculum}, seed {r.seed}: {metric} {r.metric:.3f} ({r.run})")
    assert metric is not None
    return reference[0], final_name, metric, results


def first_reached(curve: list[tuple[int, float]], level: float) -> int | None:
    """The first frame at which the curve is at or above ``level`` (``None``: never)."""
    return next((frames for frames, value in curve if value >= level), None)


def write_table(
    results: list[RunResult], metric: str, out: Path, reach: float | None = None
) -> None:
    header = [
        "curriculum",
        "seed",
        "frames",
        "stages_entered",
        "first_promotion_frame",
        *([f"final_task_{metric}_{reach:g}_frame"] if reach is not None else []),
        "wall_clock_min",
        f"final_{metric}",
        f"final_{metric}_sem",
        "run",
    ]
    rows = [
        [
            r.curriculum,
            r.seed,
            r.frames,
            r.stages_entered,
            "" if r.first_promotion is None else r.first_promotion,
            *([_blank(first_reached(r.curve, reach))] if reach is not None else []),
            f"{r.wall_clock_s / 60:.1f}",
            f"{r.metric:.4f}",
            f"{r.metric_sem:.4f}",
            str(r.run),
        ]
        for r in results
    ]
    with out.open("w", newline="") as f:
        csv.writer(f).writerows([header, *rows])
    print("| " + " | ".join(header[:-1]) + " |")
    print("|" + "---|" * (len(header) - 1))
    for row in rows:
        print("| " + " | ".join(str(v) for v in row[:-1]) + " |")


def plot(
    results: list[RunResult], order: list[str], task: str, final: str, metric: str, out: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (curves, ax) = plt.subplots(
        1, 2, figsize=(6.0 + 1.5 * len(order), 4.2), gridspec_kw={"width_ratios": [2.2, 1]}
    )
    colors = {name: f"C{i}" for i, name in enumerate(order)}
    labelled: set[str] = set()
    for r in results:
        if not r.curve:
            continue
        label = None if r.curriculum in labelled else r.curriculum
        labelled.add(r.curriculum)
        curves.plot(*zip(*r.curve, strict=True), color=colors[r.curriculum], lw=1.2, label=label)
        if r.promotions:
            marks = [(f, _value_at(r.curve, f)) for f in r.promotions]
            curves.scatter(*zip(*marks, strict=True), color=colors[r.curriculum], marker="|", s=90)
    curves.set_xlabel("frames")
    curves.set_ylabel(f"final-task {metric.replace('_', ' ')} (periodic eval)")
    curves.set_title("learning curves on the final task (| = promotion)", fontsize=10)
    nonnegative = all(r.metric >= 0 and all(v >= 0 for _, v in r.curve) for r in results)
    if nonnegative:  # a fraction or an error; a return may be negative
        curves.set_ylim(bottom=0)
    curves.grid(alpha=0.3)
    curves.legend(fontsize=9)
    rng = np.random.default_rng(0)
    for x, name in enumerate(order):
        values = np.array([r.metric for r in results if r.curriculum == name])
        ax.bar(x, values.mean(), width=0.6, color="0.85", edgecolor="0.4")
        ax.scatter(x + rng.uniform(-0.12, 0.12, len(values)), values, color="tab:blue", zorder=3)
    frames = sorted({r.frames for r in results})
    budget = f"{frames[0]:,} frames each" if len(frames) == 1 else "unequal frame budgets"
    counts = sorted({sum(r.curriculum == name for r in results) for name in order})
    seeds = str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    ax.set_xticks(range(len(order)), [name.replace("/", "\n") for name in order])  # split-by
    ax.set_xlabel("curriculum")
    ax.set_ylabel(f"final-task {metric.replace('_', ' ')}")
    heading = textwrap.fill(f"{task}, final task: {final}", 36)  # the panel is narrow
    ax.set_title(f"{heading}\n{budget}, {seeds} seeds", fontsize=10)
    if nonnegative:
        ax.set_ylim(bottom=0)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"figure: {out}")


def _blank(value: int | None) -> str | int:
    return "" if value is None else value


def _value_at(curve: list[tuple[int, float]], frames: int) -> float:
    """The curve's last value at or before ``frames`` (its first value before it starts)."""
    before = [v for f, v in curve if f <= frames]
    return before[-1] if before else curve[0][1]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", type=Path, help="sweep folder(s) or run folders")
    parser.add_argument("--out", type=Path, required=True, help="figure path (.png)")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES)
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="evaluation env seed")
    parser.add_argument("--num-envs", type=int, default=10)
    parser.add_argument(
        "--reach",
        type=float,
        default=None,
        help="also list the first frame each run's final-task curve reached this value",
    )
    parser.add_argument(
        "--order", default=None, help="curricula left to right, comma-separated (default: seen)"
    )
    parser.add_argument(
        "--split-by",
        nargs="+",
        default=[],
        metavar="KEY",
        help="config keys (e.g. curriculum.handoff) that label runs apart from their curriculum "
        "where they differ from most runs: sds/handoff=current",
    )
    parser.add_argument(
        "--metric",
        default=None,
        help="the episode statistic to score and plot (default: the task's primary metric, "
        "e.g. solved_fraction; hand_pose: pose_error too)",
    )
    parser.add_argument(
        "--title",
        default=None,
        help="the final task as the figure names it (default: its stage name in the first run)",
    )
    args = parser.parse_args(argv)
    start = time.perf_counter()
    runs = find_runs(args.paths)
    print(f"{len(runs)} runs; final-task evaluation: {args.episodes} episodes, seed {args.seed}")
    task, final, metric, results = evaluate_grid(
        runs, args.episodes, args.seed, args.num_envs, args.split_by, args.metric
    )
    seen = list(dict.fromkeys(r.curriculum for r in results))
    order = args.order.split(",") if args.order else seen
    missing = set(seen) - set(order)
    if missing:
        sys.exit(f"error: --order lacks curricula {sorted(missing)}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_table(results, metric, args.out.with_suffix(".csv"), args.reach)
    plot(results, order, task, args.title or final, metric, args.out)
    for name in order:
        values = [r.metric for r in results if r.curriculum == name]
        mean = float(np.mean(values)) if values else math.nan
        line = f"{name}: mean {mean:.3f} over {len(values)} seeds"
        if args.reach is not None:
            reached = [first_reached(r.curve, args.reach) for r in results if r.curriculum == name]
            got = [f for f in reached if f is not None]
            line += (
                f"; final-task curve at >= {args.reach:g} first at {np.mean(got):,.0f} frames "
                f"(mean of {len(got)}/{len(reached)} runs that got there)"
                if got
                else f"; no run's final-task curve reached {args.reach:g}"
            )
        print(line)
    print(f"total {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
