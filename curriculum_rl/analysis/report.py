"""The one-command report over a checkpoint: record (unless a dataset is given), run every
analysis, and write an index (``report.json`` and ``report.md``) of the numbers and figures.

Layout of the output directory::

    rollouts.h5                       the recording (when no dataset was given)
    recording.json                    what was recorded, per-variant metrics
    synergies/  synergies.{csv,json,png}
    muscles/    muscles.{csv,json,png}
    tangling/   tangling.{csv,json,png}, tangling_episodes.csv
    umap/       umap.{npz,json,png}          (skipped, with the hint, without umap-learn)
    decoding/   decoding.{csv,json,png}
    direction/  direction.{csv,json,png}
    csi/        csi.{csv,json,png}
    report.json, report.md

An analysis the dataset cannot support (e.g. active muscles of a task without muscles) is
listed as skipped, with the reason, instead of failing the report.

Bounded time: every stage has a budget whatever the checkpoint or task -- the recording
(``episodes`` per variant), the decoders (``max_rows`` rows), UMAP (``umap_rows`` rows per
layer), CSI (``len(csi_k)`` points x 2 orders x ``csi_episodes`` episodes per variant); the
report records each section's wall time (``seconds``) and the total (``wall_time_s``).
"""

from __future__ import annotations

import datetime as _dt
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from curriculum_rl.analysis import report_sections
from curriculum_rl.analysis.report_sections import DEFAULT_MAX_ROWS, AnalysisError, Section
from curriculum_rl.analysis.results import write_json

ANALYSES = ("synergies", "muscles", "tangling", "umap", "decoding", "direction", "csi")


@dataclass
class Report:
    """A finished report: where it is and what each analysis gave."""

    out: Path
    checkpoint: Path
    task: str
    dataset: Path
    recording: Any = None
    sections: list[Section] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def figures(self) -> list[Path]:
        return [p for s in self.sections for p in s.files if p.suffix == ".png"]

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.meta,
            "checkpoint": str(self.checkpoint),
            "task": self.task,
            "dataset": str(self.dataset),
            "recording": None if self.recording is None else self.recording.to_dict(),
            "analyses": {s.name: s.to_dict(self.out) for s in self.sections},
            "figures": [str(p.relative_to(self.out)) for p in self.figures],
        }

    def markdown(self) -> str:
        m = self.meta
        lines = [
            f"# Analysis report: {self.task}",
            "",
            f"- checkpoint: `{self.checkpoint}` ({m.get('frames', '?')} frames)",
            f"- dataset: `{self.dataset}` ({m.get('episodes', '?')} episodes, "
            f"{m.get('steps', '?')} steps; variants {', '.join(m.get('variants', []))})",
            f"- created: {m.get('created_at', '')} on {m.get('machine', '?')}; wall time "
            f"{m.get('wall_time_s', 0):.0f} s (recording {m.get('recording_s') or 0:.0f} s)",
            "",
        ]
        if self.recording is not None:
            lines += ["## Recording", "", "```", *self.recording.summary_lines(), "```", ""]
        for s in self.sections:
            took = f" ({s.seconds:.0f} s)" if s.seconds is not None else ""
            lines += [f"## {s.name}{took}", ""]
            if s.skipped:
                lines += [f"Skipped: {s.skipped}", ""]
                continue
            lines += ["```", *s.lines, "```", ""]
            rel = [p.relative_to(self.out).as_posix() for p in s.files]
            lines += [f"![{s.name}]({r})" for r in rel if r.endswith(".png")] + [""]
            lines += [f"- [`{r}`]({r})" for r in rel if not r.endswith(".png")] + [""]
        return "\n".join(lines)

    def summary_lines(self) -> list[str]:
        out = [f"report of {self.task} checkpoint {self.checkpoint} -> {self.out}"]
        for s in self.sections:
            out += [f"  [{s.name}] skipped: {s.skipped}"] if s.skipped else s.lines
        names = [p.relative_to(self.out).as_posix() for p in self.figures]
        out.append(f"figures: {', '.join(names)}")
        out.append(f"index: {self.out / 'report.md'}, {self.out / 'report.json'}")
        took = ", ".join(f"{s.name} {s.seconds:.0f}" for s in self.sections if s.seconds)
        rec = self.meta.get("recording_s")
        out.append(
            f"wall time {self.meta.get('wall_time_s', 0):.0f} s"
            + (f" (recording {rec:.0f} s; " if rec else " (")
            + f"{took} s) on {self.meta.get('machine', '?')}"
        )
        return out


def _machine() -> str:
    """``"<CPU model>, <n> cores"`` of this machine (best effort)."""
    import platform

    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def default_plan(ctx: Any) -> dict[str, Any]:
    """What to record when nothing is said: the task's first preset, else its last stage."""
    from curriculum_rl.analysis.presets import presets_for

    presets = presets_for(ctx.plugin)
    return {"preset": next(iter(presets))} if presets else {"on": "last"}


def make_report(
    checkpoint: str | os.PathLike | Any,
    out: str | os.PathLike,
    *,
    dataset: str | os.PathLike | None = None,
    preset: str | None = None,
    on: str | Sequence[str] | None = None,
    episodes: int | None = None,
    num_envs: int = 16,
    seed: int = 0,
    csi_episodes: int = 20,
    csi_pcs: Sequence[str | os.PathLike] | None = None,
    csi_on: str | Sequence[str] | None = None,
    csi_k: Sequence[int] | None = None,
    csi_actions: str = "clipped",
    csi_send: str = "unclipped",
    skip: Sequence[str] = (),
    max_rows: int | None = DEFAULT_MAX_ROWS,
    umap_rows: int | None = None,
    group_by_episode: bool = False,
    muscle_signal: str = "excitation",
    log: Callable[[str], None] | None = print,
) -> Report:
    """Record (if ``dataset`` is None) and analyse a checkpoint; write ``report.{json,md}``.

    Args:
        checkpoint: checkpoint file or run directory.
        out: output directory.
        dataset: an existing recording of this checkpoint to analyse instead of recording.
        preset, on, episodes: what to record (see :func:`~curriculum_rl.analysis.recorder.plan`;
            default: the task's first preset, else its last curriculum stage).
        num_envs, seed: recording and CSI envs.
        csi_episodes: CSI episodes per variant and point.
        csi_pcs: datasets whose pooled actions give the CSI basis (default: ``dataset``).
        csi_on: variants CSI evaluates on (default: those of the dataset).
        csi_k: CSI points (components removed; default all).
        csi_actions, csi_send: CSI's clipping (:mod:`curriculum_rl.analysis.csi`; default the
            reference's: PCs of clipped actions, projections sent unclipped).
        skip: analyses to leave out (names from :data:`ANALYSES`).
        max_rows: row budget of the per-layer decoders (``None``: all rows).
        umap_rows: rows per layer UMAP embeds (``None``: 5,000; ``0``: all).
        group_by_episode: decoders hold out whole episodes.
        muscle_signal: ``"excitation"`` (``ctrl``, the reference's) or ``"activation"``
            (``muscle_act``) for the synergies and active muscles.
        log: progress printer (``None`` for silence).
    """
    from curriculum_rl.analysis.csi_runner import run_csi
    from curriculum_rl.analysis.recorder import checkpoint_context, record_rollouts

    unknown = sorted(set(skip) - set(ANALYSES))
    if unknown:
        raise AnalysisError(f"unknown analyses {unknown} in skip; choose from {list(ANALYSES)}")
    say = log or (lambda _: None)
    started = time.perf_counter()
    recording_s = None
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = checkpoint_context(checkpoint)
    recording = None
    if dataset is None:
        what = (
            {"preset": preset, "on": on}
            if preset is not None or on is not None
            else default_plan(ctx)
        )
        path = out / "rollouts.h5"
        say(f"recording {what} of {ctx.task} ({ctx.path}) -> {path}")
        t0 = time.perf_counter()
        recording = record_rollouts(
            ctx, path, episodes=episodes, num_envs=num_envs, seed=seed, overwrite=True, **what
        )
        recording_s = time.perf_counter() - t0
        write_json(out / "recording.json", recording)
        for line in recording.summary_lines():
            say(line)
        dataset = path
    ds = report_sections.open_dataset(dataset)
    if ds.attrs.get("task") not in (None, "", ctx.task):
        raise AnalysisError(
            f"dataset {dataset} is a recording of task {ds.attrs.get('task')!r}, "
            f"not of the checkpoint's task {ctx.task!r}"
        )
    runners: dict[str, Callable[[Path], Section]] = {
        "synergies": lambda d: report_sections.run_synergies(ds, d, muscle_signal=muscle_signal),
        "muscles": lambda d: report_sections.run_muscles(ds, d, field_name=muscle_signal),
        "tangling": lambda d: report_sections.run_tangling(ds, d),
        "umap": lambda d: report_sections.run_umap(ds, d, max_rows=umap_rows, seed=seed),
        "decoding": lambda d: report_sections.run_decoding(
            ds, d, max_rows=max_rows, group_by_episode=group_by_episode
        ),
        "direction": lambda d: report_sections.run_direction(ds, d),
        "csi": lambda d: run_csi(
            ctx,
            [report_sections.open_dataset(p) for p in csi_pcs] if csi_pcs else ds,
            d,
            on=csi_on,
            episodes=csi_episodes,
            num_envs=num_envs,
            seed=seed,
            k_removed=csi_k,
            actions=csi_actions,
            send=csi_send,
        ),
    }
    report = Report(out, ctx.path, ctx.task, Path(dataset), recording)
    for name in ANALYSES:
        if name in skip:
            continue
        say(f"{name} ...")
        t0 = time.perf_counter()
        try:
            section = runners[name](out / name)
        except AnalysisError as exc:
            section = Section(name, skipped=str(exc))
        section.seconds = time.perf_counter() - t0
        report.sections.append(section)
    report.meta = {
        "created_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "frames": ds.attrs.get("frames"),
        "episodes": ds.n_episodes,
        "steps": ds.n_steps,
        "variants": sorted(set(ds.episode_field("variant")))
        if "variant" in ds.episode_fields
        else [],
        "recording_s": recording_s,
        "wall_time_s": time.perf_counter() - started,
        "machine": _machine(),
    }
    ds.close()
    write_json(out / "report.json", report)
    (out / "report.md").write_text(report.markdown() + "\n")
    return report
