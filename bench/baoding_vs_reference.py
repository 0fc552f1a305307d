"""Our Baoding learning curves against the reference's own, per frame, from the runs' logs.

Three comparisons, each a figure and its tables:

* ``stage01``: a run trained from scratch on SDS step 01 (``01_hold``) against the reference's
  step-01 training rollouts (``sds-curves/01_rsi_static_tb_rollout.csv``: SB3's
  ``rollout/ep_len_mean``, the mean length of the last 100 finished training episodes of the
  stochastic policy, and its solved fraction inferred as ``(return - length) / 1000``) and its
  deterministic evaluations (``01_rsi_static_evaluations.csv``, 75 episodes every 480k frames).
  Our side is read the same way: per batch, the episode-weighted mean over the most recent
  batches holding at least 100 finished episodes, so both curves average the same number of
  episodes.
* ``stage02``: the stage after the first promotion of a ``curriculum=sds`` run (e.g. one
  continued from the authors' imported step-01 policy with ``init_from=``), frames counted from
  that stage's start, against the reference's step-02 ``eval/score`` / 1000
  (``02_rsi_period_30_tb_eval_score.csv``; the reference loaded a step-01 model there too).
* ``stages``: every stage of a run on one axis of run frames, with its boundaries, its
  promotion threshold and the criterion's window mean (both as the run's evaluation events
  logged them), beside the reference's ``eval/score`` / 1000 of the same SDS step (where
  ``sds-curves`` has it) drawn from the stage's start; the timeline and each stage's eval means
  against the reference's over the same frames are printed.

Usage::

    python bench/baoding_vs_reference.py stage01 RUN_DIR [--out PNG]
    python bench/baoding_vs_reference.py stage02 RUN_DIR [--stage 02_speed_30_rp] [--out PNG]
    python bench/baoding_vs_reference.py stages RUN_DIR [--out PNG]
"""

from __future__ import annotations

import argparse
import csv
import gzip
import json
import re
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CURVES = REPO.parent / "shared" / "reference" / "sds-curves"
MILESTONES = {
    "stage01": (50_000, 200_000, 400_000, 800_000, 1_000_000, 1_600_000),
    "stage02": (50_000, 200_000, 500_000, 1_000_000, 1_500_000, 2_000_000, 3_000_000, 4_000_000),
}
TARGET_RATIO = 0.8  # issue 14: >= 0.8 x the reference's episode length at 800k and 1.6M frames
EPISODE_WINDOW = 100  # SB3's ep_info_buffer
PROMOTION_EVALS = 3  # sds's promotion window, in evaluations
DEFAULT_EVAL_EVERY = 51_200  # eval.every_frames, when a run's config is not beside its logs
WALL_TIME = "wall_time_s"  # read_run's key for the training seconds per logged frame count


def read_reference(path: Path) -> dict[str, np.ndarray]:
    """A reference curve CSV as column name -> float array."""
    if not path.exists():
        sys.exit(f"error: reference curve {path} not found (pass --curves DIR)")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def read_run(run_dir: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """metrics.csv of a run (or metrics.csv.gz, as runs' logs are kept in the repo) as
    metric -> (frames, values), with the training seconds at each logged frame count under
    :data:`WALL_TIME`."""
    path = run_dir / "metrics.csv"
    if not path.exists() and path.with_suffix(".csv.gz").exists():
        path = path.with_suffix(".csv.gz")
    if not path.exists():
        sys.exit(f"error: {path} not found: pass a run directory")
    series: dict[str, list[tuple[float, float]]] = {}
    wall: dict[float, float] = {}
    with gzip.open(path, "rt", newline="") if path.suffix == ".gz" else path.open(newline="") as f:
        for row in csv.DictReader(f):
            frames = float(row["frames"])
            series.setdefault(row["metric"], []).append((frames, float(row["value"])))
            wall.setdefault(frames, float(row["wall_time_s"]))
    series[WALL_TIME] = sorted(wall.items())
    return {k: tuple(np.array(c) for c in zip(*v, strict=True)) for k, v in series.items()}


def episode_window_mean(
    counts: np.ndarray, means: np.ndarray, window: int = EPISODE_WINDOW
) -> np.ndarray:
    """Per batch, the mean over the last ``window`` finished episodes (SB3's rolling
    ``ep_len_mean``), from per-batch episode counts and means: the newest batches are taken
    whole until they hold ``window`` episodes, the oldest of them only in part."""
    out = np.full(len(means), np.nan)
    for i in range(len(means)):
        need, total, weight = float(window), 0.0, 0.0
        for j in range(i, -1, -1):
            take = min(counts[j], need)
            total += take * means[j]
            weight += take
            need -= take
            if need <= 0:
                break
        if weight > 0:
            out[i] = total / weight
    return out


def at(frames: np.ndarray, values: np.ndarray, frame: float) -> float:
    """The curve's value at ``frame`` (linear interpolation; NaN outside the curve)."""
    if len(frames) == 0 or frame < frames[0] or frame > frames[-1]:
        return float("nan")
    return float(np.interp(frame, frames, values))


def window_mean(
    frames: np.ndarray, values: np.ndarray, frame: float, spread: float, upto: float = np.inf
) -> float:
    """The curve's mean over ``frame * (1 +- spread)``, cut at ``upto`` (NaN unless the curve
    covers it all): both curves are noisy from batch to batch, so milestones are also compared
    on this; a milestone at the run's end is compared over the window's first half, on both."""
    lo, hi = frame * (1 - spread), min(frame * (1 + spread), upto)
    if len(frames) == 0 or lo < frames[0] or hi > frames[-1]:
        return float("nan")
    return float(np.interp(np.linspace(lo, hi, 101), frames, values).mean())


def training_curves(
    metrics: dict, keys: tuple[str, ...] = ("train/episode_length", "train/solved_fraction")
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Our per-batch training means ``keys`` (by default episode length and solved fraction)
    over the last 100 episodes."""
    frames, counts = metrics["train/episodes"]
    out = {}
    for key in keys:
        f, v = metrics[key]
        if not np.array_equal(f, frames):  # batches without finished episodes log no means
            keep = np.isin(frames, f)
            c = counts[keep]
        else:
            c = counts
        out[key] = (f, episode_window_mean(c, v))
    return out


def pyplot():  # noqa: ANN201
    """matplotlib's pyplot on the file-only backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, out: Path) -> None:  # noqa: ANN001
    """Write ``fig`` to ``out`` and say where."""
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"figure: {out}")


def stage01(args: argparse.Namespace) -> None:
    plt = pyplot()
    metrics = read_run(args.run)
    ours = training_curves(metrics)
    ref = read_reference(args.curves / "01_rsi_static_tb_rollout.csv")
    ref_eval = read_reference(args.curves / "01_rsi_static_evaluations.csv")
    ref_f, ref_len = ref["timesteps"], ref["ep_len_mean"]
    ref_solved = ref["inferred_solved_frac_(R-L)/1000"]
    our_f, our_len = ours["train/episode_length"]
    sol_f, our_solved = ours["train/solved_fraction"]
    last = float(our_f[-1])

    print(f"run: {args.run} ({last:,.0f} frames)")
    spread = args.window
    print(
        "| frames | ep. length ours | reference | ours / ref | "
        f"ours / ref, mean over +-{spread:.0%} | solved ours | reference |"
    )
    print("|---|---|---|---|---|---|---|")

    def wide_ratio(m: float) -> float:
        return window_mean(our_f, our_len, m, spread, last) / window_mean(
            ref_f, ref_len, m, spread, last
        )

    cut_at_end = []
    for m in MILESTONES["stage01"]:
        lo, lr = at(our_f, our_len, m), at(ref_f, ref_len, m)
        wide = wide_ratio(m)
        mark = ""
        if m <= last < m * (1 + spread):
            mark = "*"
            cut_at_end.append(m)
        so, sr = at(sol_f, our_solved, m), at(ref_f, ref_solved, m)
        print(
            f"| {m / 1e3:,.0f}k | {lo:.1f} | {lr:.1f} | {lo / lr:.2f} | {wide:.2f}{mark} "
            f"| {so:.3f} | {sr:.3f} |"
        )
    for m in cut_at_end:
        print(f"* the run ends at {last:,.0f}: window {m * (1 - spread):,.0f}-{last:,.0f}, both")
    for m in (800_000, 1_600_000):
        if m > last:
            continue
        ratio = at(our_f, our_len, m) / at(ref_f, ref_len, m)
        wide = wide_ratio(m)
        verdict = "meets" if min(ratio, wide) >= TARGET_RATIO else "misses"
        print(
            f"at {m / 1e6:.1f}M frames: {ratio:.2f} x the reference ({wide:.2f} over +-"
            f"{spread:.0%}), {verdict} >= {TARGET_RATIO}"
        )

    cut = ref_f <= max(last, 1_600_000) * 1.02
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    ax = axes[0]
    ax.plot(ref_f[cut] / 1e6, ref_len[cut], color="0.4", label="reference (its TensorBoard log)")
    ax.plot(
        ref_f[cut] / 1e6, TARGET_RATIO * ref_len[cut], ":", color="0.6", label="0.8 x reference"
    )
    ax.plot(our_f / 1e6, our_len, color="tab:blue", label="curriculum-rl")
    ax.set_ylabel("training episode length (steps, last 100 episodes)")
    ax.set_title("Training episode length (stochastic policy)")
    ax = axes[1]
    ax.plot(ref_f[cut] / 1e6, ref_solved[cut], color="0.4", label="reference, (R - L) / 1000")
    ax.plot(sol_f / 1e6, our_solved, color="tab:blue", label="curriculum-rl")
    ax.set_ylabel("training solved fraction (last 100 episodes)")
    ax.set_title("Training solved fraction")
    ax = axes[2]
    ecut = ref_eval["timesteps"] <= max(last, 1_600_000) * 1.02
    ax.plot(
        ref_eval["timesteps"][ecut] / 1e6,
        ref_eval["inferred_solved_frac_(R-L)/1000"][ecut],
        "s-",
        color="0.4",
        label="reference (75 episodes / 480k frames)",
    )
    if "eval/solved_fraction" in metrics:
        ef, ev = metrics["eval/solved_fraction"]
        ax.plot(ef / 1e6, ev, "o-", ms=3, color="tab:blue", label="curriculum-rl (20 episodes)")
    ax.set_ylabel("eval solved fraction (deterministic policy)")
    ax.set_title("Deterministic evaluation")
    for ax in axes:
        ax.set_xlabel("frames in stage 01_hold (millions)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Baoding SDS step 01 from scratch, the paper's settings: ours vs the reference")
    save(
        fig,
        args.out or REPO / "curriculum_rl_tasks" / "baoding" / "docs" / "stage01_vs_reference.png",
    )


def stage02(args: argparse.Namespace) -> None:
    plt = pyplot()
    timeline = read_timeline(args.run)
    rows = [r for r in timeline if r["name"] == args.stage]
    if not rows:
        stages = ", ".join(r["name"] for r in timeline)
        sys.exit(
            f"error: stage {args.stage!r} not in {args.run / 'timeline.csv'} (stages: {stages})"
        )
    start = float(rows[0]["start_frame"])
    metrics = read_run(args.run)
    ef, ev = metrics["eval/solved_fraction"]
    inside = ef > start
    if rows[0].get("end_frame"):
        inside &= ef <= float(rows[0]["end_frame"])
    ef, ev = ef[inside] - start, ev[inside]
    ref = read_reference(args.curves / "02_rsi_period_30_tb_eval_score.csv")
    rf, rv = ref["timesteps"], ref["solved_frac_score/1000"]
    print(f"run: {args.run}, stage {args.stage} from frame {start:,.0f} ({ef[-1]:,.0f} frames in)")
    # Both eval curves are noisy (the reference's: a few episodes every 10k frames; ours: 20
    # every eval), so besides the eval nearest each milestone the mean of all evals up to that
    # one.
    print(
        "| frames in stage | ours, nearest eval | reference eval/score / 1000, nearest | "
        "ours, mean of evals so far | reference, mean of evals so far |"
    )
    print("|---|---|---|---|---|")
    last = float(ef[-1])
    marks = [m for m in MILESTONES["stage02"] if m <= last * 1.1]
    if not marks or last > marks[-1] * 1.1:
        marks.append(last)
    for m in marks:
        i, j = int(np.abs(ef - m).argmin()), int(np.abs(rf - m).argmin())
        print(
            f"| {m / 1e3:,.0f}k | {ev[i]:.3f} ({ef[i] / 1e3:,.0f}k) | {rv[j]:.3f} "
            f"({rf[j] / 1e3:,.0f}k) | {ev[ef <= ef[i]].mean():.3f} | "
            f"{rv[rf <= rf[j]].mean():.3f} |"
        )
    span = promotion_span(args.run)
    ours = (
        f"{np.convolve(ev, np.ones(PROMOTION_EVALS) / PROMOTION_EVALS, 'valid').max():.3f}"
        if len(ev) >= PROMOTION_EVALS
        else f"n/a ({len(ev)} evals)"
    )
    print(
        f"\nreference step 02, eval/score / 1000: best single eval {rv.max():.3f}; best mean "
        f"over {span / 1e3:,.0f}k frames (the span of our promotion window: "
        f"{PROMOTION_EVALS} evals) {best_span_mean(rf, rv, span):.3f}; mean of all "
        f"{rv.mean():.3f}. Ours: best mean of {PROMOTION_EVALS} consecutive evals {ours}"
    )
    fig, ax = plt.subplots(figsize=(8, 4.3))
    cut = rf <= max(ef[-1], 200_000) * 1.05
    ax.plot(rf[cut] / 1e6, rv[cut], color="0.4", label="reference eval/score / 1000")
    ax.plot(ef / 1e6, ev, "o-", ms=3, color="tab:blue", label="curriculum-rl eval solved fraction")
    ax.set_xlabel(f"frames in stage {args.stage} (millions)")
    ax.set_ylabel("eval solved fraction")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Baoding SDS step 02 from the authors' step-01 policy: ours vs the reference")
    save(
        fig,
        args.out or REPO / "curriculum_rl_tasks" / "baoding" / "docs" / "stage02_vs_reference.png",
    )


_PROGRESS = re.compile(r"solved_fraction (\S+)/(\S+), window (\d+)/(\d+)")


def read_timeline(run: Path) -> list[dict[str, str]]:
    """A run's ``timeline.csv`` rows (one per stage entered)."""
    path = run / "timeline.csv"
    if not path.exists():
        sys.exit(f"error: {path} not found: pass a run directory")
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def criterion_progress(run: Path) -> dict[str, np.ndarray]:
    """Per evaluation event of a run: ``frames``, ``stage``, the criterion's ``window_mean``
    (NaN until its window is full) and ``threshold``, parsed from ``events.jsonl``."""
    rows = []
    thresholds: dict[int, float] = {}
    path = run / "events.jsonl"
    lines = path.read_text().splitlines() if path.exists() else []
    for line in lines:
        event = json.loads(line)
        if event.get("event") == "stage_end" and event.get("value") is not None:
            # The promoting evaluation's event comes after the transition (with the next
            # stage's empty window): its window mean is the stage end's value.
            stage = event["stage"]
            rows.append((event["frames"], stage, event["value"], thresholds.get(stage, np.nan)))
            continue
        match = _PROGRESS.search(str(event.get("progress", "")))
        if event.get("event") != "evaluation" or match is None:
            continue
        mean, threshold, filled, size = match.groups()
        full = int(filled) >= int(size)
        thresholds[event["stage"]] = float(threshold)
        rows.append((event["frames"], event["stage"], float(mean) if full else np.nan, threshold))
    names = ("frames", "stage", "window_mean", "threshold")
    cols = list(zip(*rows, strict=True)) if rows else [()] * 4
    return {k: np.array(c, dtype=float) for k, c in zip(names, cols, strict=True)}


def reference_eval_curve(curves: Path, stage: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The reference's ``eval/score`` / 1000 for the SDS step a stage is named after (its
    ``NN_`` prefix), as ``(frames into the step, score)``; ``None`` where none is stored."""
    step = stage.split("_", 1)[0]
    found = sorted(curves.glob(f"{step}_*_tb_eval_score.csv")) if step.isdigit() else []
    if not found:
        return None
    ref = read_reference(found[0])
    return ref["timesteps"], ref["solved_frac_score/1000"]


def stages(args: argparse.Namespace) -> None:
    plt = pyplot()
    timeline = read_timeline(args.run)
    metrics = read_run(args.run)
    ef, ev = metrics["eval/solved_fraction"]
    progress = criterion_progress(args.run)
    last = float(max(ef[-1] if len(ef) else 0.0, metrics[WALL_TIME][0][-1]))
    print(f"run: {args.run}\n\ntimeline.csv:\n")
    print("| stage | start frame | end frame | reason | metric | value | hand-off |")
    print("|---|---|---|---|---|---|---|")
    for r in timeline:
        end = f"{float(r['end_frame']):,.0f}" if r["end_frame"] else "(running)"
        value = f"{float(r['value']):.3f}" if r["value"] else ""
        print(
            f"| {r['name']} | {float(r['start_frame']):,.0f} | {end} | {r['reason']} | "
            f"{r['metric']} | {value} | {r['handoff']} |"
        )
    print(
        "\n| stage | frames in it | evals | ours: first eval, mean of evals | threshold | "
        "reference over the same frames: first eval, mean |"
    )
    print("|---|---|---|---|---|---|")
    fig, ax = plt.subplots(figsize=(9, 4.6))
    span = promotion_span(args.run)
    labelled = False  # the reference's curves carry their legend entries once
    for k, r in enumerate(timeline):
        start = float(r["start_frame"])
        end = float(r["end_frame"]) if r["end_frame"] else last
        inside = (ef > start) & (ef <= end)
        v = ev[inside]
        mine = progress["stage"] == float(r["index"])
        threshold = progress["threshold"][mine]
        ref = reference_eval_curve(args.curves, r["name"])
        ref_text = "(not in sds-curves)"
        if ref is not None:
            rf, rv = ref
            cut = rf <= end - start
            if cut.any():
                ref_text = f"{rv[cut][0]:.3f}, {rv[cut].mean():.3f} (to {rf[cut][-1] / 1e3:,.0f}k)"
            x, y = rf[cut], rv[cut]
            label = "reference eval/score / 1000 (same step)"
            first = not labelled
            labelled = True
            ax.plot((start + x) / 1e6, y, color="0.7", lw=0.7, label=label if first else None)
            trailing = [y[(x > f - span) & (x <= f)].mean() for f in x]
            label = f"reference, mean over the last {span / 1e3:,.0f}k frames"
            ax.plot(
                (start + x) / 1e6, trailing, color="0.3", lw=1.4, label=label if first else None
            )
        ours = f"{v[0]:.3f}, {v.mean():.3f}" if len(v) else "-"
        thr = f"{threshold[-1]:.2f}" if len(threshold) else "-"
        print(f"| {r['name']} | {end - start:,.0f} | {len(v)} | {ours} | {thr} | {ref_text} |")
        if k:
            ax.axvline(start / 1e6, color="k", lw=0.8, ls=":")
        ax.text(
            start / 1e6,
            1.01,
            f" {r['name']}",
            fontsize=7,
            va="bottom",
            transform=ax.get_xaxis_transform(),
        )
        if len(threshold):
            ax.hlines(
                threshold[-1],
                start / 1e6,
                end / 1e6,
                colors="tab:red",
                linestyles="--",
                lw=1.0,
                label="promotion threshold" if k == 0 else None,
            )
    episodes = eval_config(args.run).get("episodes", "?")
    label = f"eval solved fraction ({episodes} episodes)"
    ax.plot(ef / 1e6, ev, "o", ms=3, color="tab:blue", label=label)
    pf, pm = progress["frames"], progress["window_mean"]
    ax.plot(pf / 1e6, pm, "-", color="tab:blue", lw=1.4, label="the criterion's window mean")
    ax.set_xlabel("frames of this run (millions); dotted lines: promotions")
    ax.set_ylabel("eval solved fraction")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(args.title, pad=16)
    save(fig, args.out or args.run / "stages_vs_reference.png")


def eval_config(run: Path) -> dict:
    """The ``eval`` settings of a run's saved ``config.yaml`` (empty without one)."""
    import yaml

    path = run / "config.yaml"
    config = yaml.safe_load(path.read_text()) if path.exists() else {}
    return config.get("eval") or {}


def promotion_span(run: Path) -> float:
    """Frames covered by ``PROMOTION_EVALS`` consecutive evaluations of a run (its saved
    ``eval.every_frames``)."""
    every = float(eval_config(run).get("every_frames") or DEFAULT_EVAL_EVERY)
    return PROMOTION_EVALS * every


def best_span_mean(frames: np.ndarray, values: np.ndarray, span: float) -> float:
    """The best mean of a curve's points over any ``span`` frames (from each point on)."""
    return max(values[(frames >= f) & (frames < f + span)].mean() for f in frames)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="comparison", required=True)
    for name, fn in (("stage01", stage01), ("stage02", stage02), ("stages", stages)):
        p = sub.add_parser(name)
        p.add_argument("run", type=Path, help="run directory")
        p.add_argument("--curves", type=Path, default=CURVES, help="reference sds-curves folder")
        p.add_argument("--out", type=Path, default=None, help="figure path")
        p.add_argument(
            "--window", type=float, default=0.1, help="milestone window, a fraction of its frames"
        )
        if name == "stage02":
            p.add_argument("--stage", default="02_speed_30_rp", help="stage name to compare")
        if name == "stages":
            p.add_argument(
                "--title", default="Baoding SDS: evaluations per stage against the reference"
            )
        p.set_defaults(fn=fn)
    args = parser.parse_args(argv)
    args.fn(args)


if __name__ == "__main__":
    main()
