"""The learning-curve figure: evaluation metric and episode return vs frames, stages marked.

In the spirit of the paper's Figure 1I (the 32 curriculum steps on one axis).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from curriculum_rl.train.run_dir import read_metrics, read_timeline


def curve_metrics(primary_metric: str) -> tuple[str, ...]:
    """The metrics the learning curve draws."""
    return (f"eval/{primary_metric}", f"eval/final/{primary_metric}", "train/episode_return")


def plot_learning_curve(
    run_dir: str | Path,
    primary_metric: str,
    out: str | Path,
    series: Mapping[str, Sequence[tuple[int, float]]] | None = None,
) -> Path:
    """Draw ``learning_curve.png`` from ``series`` (metric -> [(frames, value)], e.g. the
    logger's in-memory :data:`curve_metrics`, so a long run's redraws do not re-read its whole
    ``metrics.csv``; read from that file when not given) and ``timeline.csv``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    if series is None:
        series = read_metrics(run_dir / "metrics.csv")
    timeline = (
        read_timeline(run_dir / "timeline.csv") if (run_dir / "timeline.csv").exists() else []
    )
    fig, ax = plt.subplots(figsize=(10, 4.5))
    plotted = False
    for key, style, label in (
        (f"eval/{primary_metric}", "-o", f"eval {primary_metric} (current stage)"),
        (f"eval/final/{primary_metric}", "--s", f"eval {primary_metric} (final task)"),
    ):
        points = series.get(key)
        if points:
            xs, ys = zip(*points, strict=True)
            ax.plot([x / 1e6 for x in xs], ys, style, ms=3, label=label)
            plotted = True
    ax.set_xlabel("frames (millions)")
    ax.set_ylabel(primary_metric)
    returns = series.get("train/episode_return")
    if returns:
        ax2 = ax.twinx()
        xs, ys = zip(*returns, strict=True)
        ax2.plot([x / 1e6 for x in xs], ys, color="0.6", lw=1, label="train episode return")
        ax2.set_ylabel("train episode return", color="0.4")
    for row in timeline:
        start = int(row["start_frame"]) / 1e6
        ax.axvline(start, color="tab:red", lw=0.8, alpha=0.5)
        ax.text(
            start,
            1.01,
            row["index"],
            transform=ax.get_xaxis_transform(),
            fontsize=7,
            color="tab:red",
            ha="left",
            va="bottom",
        )
    if plotted:
        ax.legend(loc="upper left", fontsize=8)
    ax.set_title("learning curve (red lines: stage starts, labelled by stage index)", fontsize=9)
    fig.tight_layout()
    out = Path(out)
    tmp = out.with_name(f".{out.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out
