"""Frames and wall-clock time until runs' training curves reach a level, side by side.

For training presets that change the frames per second and the gradient steps per frame
(``algo=fast`` against the paper's settings, say): each run's training episode length (or
another per-batch training mean) averaged over its last 100 finished episodes, as SB3's
``ep_len_mean`` and ``bench/baoding_vs_reference.py`` read it, so runs with other env counts
average the same number of episodes. For each run it prints the first batch at which that
curve reaches ``--reach``, with the frames and the training wall-clock (``wall_time_s`` of
``metrics.csv``: summed over a run's pieces, evaluations included), the curve at milestone
frames, and every run's time relative to the first's; the figure shows the curves per frame and
per hour.

Usage::

    python bench/time_to_skill.py RUN_A RUN_B [--labels A B] [--reach 100] [--out PNG]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baoding_vs_reference import WALL_TIME, pyplot, read_run, save, training_curves  # noqa: E402

MILESTONES = (100_000, 200_000, 400_000, 800_000, 1_200_000, 1_600_000)


def training_curve(run: Path, metric: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(frames, wall seconds, 100-episode mean of metric)`` per batch of a run."""
    metrics = read_run(run)
    if metric not in metrics:
        sys.exit(f"error: {run} logged no {metric!r}")
    f, curve = training_curves(metrics, (metric,))[metric]
    return f, np.interp(f, *metrics[WALL_TIME]), curve


def first_reach(frames: np.ndarray, seconds: np.ndarray, curve: np.ndarray, level: float):
    """``(frames, seconds)`` of the first batch whose curve is ``>= level`` (None if none)."""
    hit = np.nonzero(curve >= level)[0]
    if not hit.size:
        return None
    i = int(hit[0])
    return float(frames[i]), float(seconds[i])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, nargs="+", help="run directories; the first is the base")
    parser.add_argument("--labels", nargs="*", default=None, help="one label per run")
    parser.add_argument("--metric", default="train/episode_length")
    parser.add_argument("--reach", type=float, default=100.0, help="the level to reach")
    parser.add_argument("--out", type=Path, default=None, help="figure path")
    args = parser.parse_args(argv)
    labels = args.labels or [r.name for r in args.runs]
    if len(labels) != len(args.runs):
        sys.exit(f"error: {len(args.runs)} runs but {len(labels)} labels")
    curves = [training_curve(r, args.metric) for r in args.runs]
    name = args.metric.split("/")[-1].replace("_", " ")
    print(f"{name}, mean of the last 100 training episodes; reach = {args.reach:g}")
    print("| run | frames/s | first reaches it at | frames | wall-clock | vs the first run |")
    print("|---|---|---|---|---|---|")
    base = first_reach(*curves[0], args.reach)
    for label, run, (f, s, c) in zip(labels, args.runs, curves, strict=True):
        fps = f[-1] / s[-1] if s[-1] > 0 else float("nan")
        hit = first_reach(f, s, c, args.reach)
        if hit is None:
            print(f"| {label} | {fps:.0f} | not reached by {f[-1]:,.0f} frames ({run}) | | | |")
            continue
        rel = (
            f"{hit[1] / base[1]:.2f}x the time, {hit[0] / base[0]:.2f}x the frames"
            if base is not None
            else "the first run did not reach it"
        )
        print(
            f"| {label} | {fps:.0f} | batch at {hit[0]:,.0f} | {hit[0] / 1e3:,.0f}k | "
            f"{hit[1] / 60:.1f} min | {rel} |"
        )
    print("\n| frames | " + " | ".join(labels) + " |")
    print("|---|" + "---|" * len(labels))
    for m in MILESTONES:
        cells = [f"{np.interp(m, f, c):.1f}" if f[0] <= m <= f[-1] else "" for f, _, c in curves]
        if any(cells):
            print(f"| {m / 1e3:,.0f}k | " + " | ".join(cells) + " |")
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for label, (f, s, c) in zip(labels, curves, strict=True):
        axes[0].plot(f / 1e6, c, label=label)
        axes[1].plot(s / 3600, c, label=label)
    for ax, xlabel in zip(axes, ("frames (millions)", "training wall-clock (hours)"), strict=True):
        ax.axhline(args.reach, color="0.5", ls="--", lw=0.8)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"training {name} (last 100 episodes)")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"time to a training {name} of {args.reach:g}: per frame and per hour")
    save(fig, args.out or Path("time_to_skill.png"))


if __name__ == "__main__":
    main()
