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
    """Writes scalar metrics to ``metrics.csv`` (always) and TensorBoard (optionally).

    Metric names are a contract: ``train/*``, ``eval/*``, ``curriculum/*``, ``time/*``.

    Args:
        run_dir: the run directory.
        tensorboard: also write TensorBoard event files under ``tb/``.
        elapsed_before: seconds of training before this process (a resumed run's checkpoint),
            so ``wall_time_s`` continues across resumes.
        keep: metrics also kept in memory (:attr:`kept`, e.g. for the learning curve), read
            once from an existing ``metrics.csv`` and then appended to.
    """

    def __init__(
        self,
        run_dir: RunDir,
        tensorboard: bool = False,
        elapsed_before: float = 0.0,
        keep: Iterable[str] = (),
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
        self._tb = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError as exc:  # pragma: no cover - depends on the install
                raise ImportError(
                    "logger.backend=tensorboard needs the tensorboard package: "
                    "pip install 'curriculum-rl[tensorboard]'"
                ) from exc
            self._tb = SummaryWriter(str(run_dir.tensorboard))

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
            if self._tb is not None and math.isfinite(value):
                self._tb.add_scalar(key, value, frames)
        self._file.flush()

    def close(self) -> None:
        """Flush and close the writers."""
        self._file.close()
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
