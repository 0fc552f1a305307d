"""The run directory: resolved config, metrics, events, curriculum timeline, checkpoints, figure.

Layout::

    <run_dir>/
      config.yaml          the resolved config of the run
      metrics.csv          long format: frames, wall_time_s, metric, value
      events.jsonl         one JSON object per event (start, resume, transition, fault, end)
      timeline.csv         one row per stage: index, name, start/end frame, reason, metric, value
      checkpoints/         ckpt_<frames>.pt (atomic writes)
      learning_curve.png   eval metric vs frames with stage boundaries
      tb/                  TensorBoard events (logger.backend=tensorboard)
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

from curriculum_rl.curriculum.curriculum import StageRecord


class RunDir:
    """Paths and writers of one run directory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root).expanduser().resolve()
        self.root.mkdir(parents=True, exist_ok=True)
        self.checkpoints = self.root / "checkpoints"
        self.config = self.root / "config.yaml"
        self.metrics = self.root / "metrics.csv"
        self.events = self.root / "events.jsonl"
        self.timeline = self.root / "timeline.csv"
        self.figure = self.root / "learning_curve.png"
        self.tensorboard = self.root / "tb"

    def event(self, kind: str, **fields: Any) -> None:
        """Append an event (``kind`` plus fields) to ``events.jsonl``."""
        record = {"event": kind, "time": time.time(), **fields}
        with open(self.events, "a") as f:
            f.write(json.dumps(record, default=str) + "\n")

    def write_timeline(self, records: Iterable[StageRecord]) -> None:
        """Rewrite ``timeline.csv`` from the curriculum's records."""
        rows = [asdict(r) for r in records]
        tmp = self.timeline.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(StageRecord.__dataclass_fields__))
            writer.writeheader()
            writer.writerows(rows)
        tmp.replace(self.timeline)


class MetricsLogger:
    """Writes scalar metrics to ``metrics.csv`` (always) and optionally to TensorBoard, W&B or
    MLflow (the latter two through TorchRL's loggers).

    Metric names are a contract: ``train/*``, ``eval/*``, ``curriculum/*``, ``time/*``.

    Args:
        run_dir: the run directory.
        backend: ``csv``, ``tensorboard``, ``wandb`` or ``mlflow``.
        elapsed_before: seconds of training before this process (a resumed run's checkpoint),
            so ``wall_time_s`` continues across resumes.
        keep: metrics also kept in memory (:attr:`kept`, e.g. for the learning curve), read
            once from an existing ``metrics.csv`` and then appended to.
        project: W&B project / MLflow experiment name.
        offline: W&B without a server (kept under ``<run dir>/wandb``).
        tracking_uri: MLflow tracking URI (default ``sqlite:///<run dir>/mlflow.db``).
    """

    def __init__(
        self,
        run_dir: RunDir,
        backend: str = "csv",
        elapsed_before: float = 0.0,
        keep: Iterable[str] = (),
        project: str = "curriculum-rl",
        offline: bool = False,
        tracking_uri: str | None = None,
    ) -> None:
        self.run_dir = run_dir
        self._start = time.time() - float(elapsed_before)
        new = not run_dir.metrics.exists()
        self.kept: dict[str, list[tuple[int, float]]] = {k: [] for k in keep}
        if self.kept and not new:
            for key, points in read_metrics(run_dir.metrics).items():
                if key in self.kept:
                    self.kept[key] = points
        self._file = open(run_dir.metrics, "a", newline="")
        self._csv = csv.writer(self._file)
        if new:
            self._csv.writerow(["frames", "wall_time_s", "metric", "value"])
        self._tb = _tensorboard(run_dir) if backend == "tensorboard" else None
        self._tracker = None
        if backend == "wandb":
            self._tracker = _wandb(run_dir, project, offline)
        elif backend == "mlflow":
            self._tracker = _mlflow(run_dir, project, tracking_uri)

    @classmethod
    def for_run(
        cls,
        run_dir: RunDir,
        logger_cfg: Any,
        keep: Iterable[str],
        elapsed_before: float,
        resumed_at: int | None = None,
    ) -> MetricsLogger:
        """The logger a run's ``logger`` config asks for; a run resumed at frame ``resumed_at``
        first moves the rows past it aside (:func:`discard_metrics_after`)."""
        if resumed_at is not None:
            discard_metrics_after(run_dir.metrics, resumed_at)
        return cls(
            run_dir,
            backend=str(logger_cfg.backend),
            elapsed_before=elapsed_before,
            keep=keep,
            project=str(logger_cfg.get("project", "curriculum-rl")),
            offline=bool(logger_cfg.get("offline", False)),
            tracking_uri=logger_cfg.get("tracking_uri"),
        )

    def elapsed(self) -> float:
        """Seconds of training so far, including those before a resume."""
        return time.time() - self._start

    def log(self, metrics: Mapping[str, float], frames: int) -> None:
        """Record ``metrics`` at ``frames``; non-finite values are written as they are."""
        wall = round(self.elapsed(), 3)
        for key, value in metrics.items():
            value = float(value)
            self._csv.writerow([frames, wall, key, value])
            if key in self.kept:
                self.kept[key].append((frames, value))
        if self._tracker is not None:
            finite = {k: float(v) for k, v in metrics.items() if math.isfinite(float(v))}
            if finite:
                self._tracker.log_metrics(finite, step=frames)
            if self._tb is not None and math.isfinite(value):
                self._tb.add_scalar(key, value, frames)
        self._file.flush()

    def close(self) -> None:
        """Flush and close the writers."""
        self._file.close()
        if self._tracker is not None:
            _finish(self._tracker)
            self._tracker = None
        if self._tb is not None:
            self._tb.close()


def read_metrics(path: str | Path) -> dict[str, list[tuple[int, float]]]:
    """Read ``metrics.csv`` back as metric -> [(frames, value), ...]."""
    series: dict[str, list[tuple[int, float]]] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            series.setdefault(row["metric"], []).append((int(row["frames"]), float(row["value"])))
    return series


def read_timeline(path: str | Path) -> list[dict[str, str]]:
    """Read ``timeline.csv`` back as rows of strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def load_events(path: str | Path) -> list[dict[str, Any]]:
    """Read ``events.jsonl`` back."""
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def _tensorboard(run_dir: RunDir) -> Any:
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            "logger.backend=tensorboard needs the tensorboard package: "
            "pip install 'curriculum-rl[tensorboard]'"
        ) from exc
    return SummaryWriter(str(run_dir.tensorboard))


def _run_name(run_dir: RunDir) -> str:
    return run_dir.root.name


def _wandb(run_dir: RunDir, project: str, offline: bool) -> Any:
    """A TorchRL W&B logger; the run id follows from the run directory, so a resumed run
    continues the same W&B run."""
    import hashlib
    import os

    try:
        import wandb  # noqa: F401
        from torchrl.record.loggers.wandb import WandbLogger
    except ImportError as exc:
        raise ImportError(
            "logger.backend=wandb needs the wandb package: pip install 'curriculum-rl[wandb]'"
        ) from exc
    if offline:
        os.environ["WANDB_MODE"] = "offline"
    run_id = hashlib.sha1(str(run_dir.root).encode()).hexdigest()[:16]
    return WandbLogger(
        _run_name(run_dir),
        offline=offline,
        save_dir=str(run_dir.root),
        id=run_id,
        project=project,
        log_env_packages=False,
        mode="offline" if offline else None,
    )


def _mlflow(run_dir: RunDir, project: str, tracking_uri: str | None) -> Any:
    try:
        import mlflow  # noqa: F401
        from torchrl.record.loggers.mlflow import MLFlowLogger
    except ImportError as exc:
        raise ImportError(
            "logger.backend=mlflow needs the mlflow package: pip install 'curriculum-rl[mlflow]'"
        ) from exc
    uri = tracking_uri or f"sqlite:///{run_dir.root / 'mlflow.db'}"
    return MLFlowLogger(project, uri, tags={"run_dir": str(run_dir.root)})


def _finish(tracker: Any) -> None:
    experiment = getattr(tracker, "experiment", None)
    finish = getattr(experiment, "finish", None)
    if callable(finish):  # W&B
        finish()
    else:
        import sys

        mlflow = sys.modules.get("mlflow")
        if mlflow is not None:
            mlflow.end_run()


def discard_metrics_after(path: Path, frames: int) -> None:
    """On resume, move metric rows past the checkpoint to ``metrics.discarded.csv``.

    Those frames are collected again; keeping both would double-count them in plots.
    """
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    if not lines:
        return
    header, keep, drop = lines[0], [lines[0]], []
    for line in lines[1:]:
        (keep if int(line.split(",", 1)[0]) <= frames else drop).append(line)
    if drop:
        discarded = path.with_name("metrics.discarded.csv")
        new = not discarded.exists()
        with open(discarded, "a") as f:
            if new:
                f.write(header)
            f.writelines(drop)
        tmp = path.with_suffix(".csv.tmp")
        tmp.write_text("".join(keep))
        tmp.replace(path)
