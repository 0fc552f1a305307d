"""Number of active muscles as a function of the activation threshold (Figure 4C).

A muscle is active in a time step if its activation strictly exceeds the threshold; the curve is
the mean over time steps of the number of active muscles (with its standard deviation over steps).
The paper reports the value at a 5% threshold (about 6 of 39 muscles for hand pose, over 17 for
Baoding). Thresholds are absolute activation values, so activations are expected in [0, 1].

Which signal: the reference's ``muscle_act`` was ``env.last_ctrl``, the excitation after the
sigmoid muscle mapping, which our recorder calls ``ctrl``; that is the default. Our ``muscle_act``
is MuJoCo's activation state ``data.act`` (the default before), which follows ``ctrl`` through the
activation dynamics (tau_act 10 ms, tau_deact 40 ms), so it is smoother and its counts differ
(the step-01 hold policy: 12.0 vs 13.6 muscles above 5%). Both lie in [0, 1]; pass
``field_name="muscle_act"`` (or ``"activation"``) for the activation state.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.dataset import EpisodeSelection, RolloutDataset, write_csv, write_json
from curriculum_rl.analysis.signals import MUSCLE_SIGNALS, muscle_field

REPORT_THRESHOLD = 0.05


def default_thresholds() -> np.ndarray:
    """0, 0.01, ..., 1.0."""
    return np.round(np.linspace(0.0, 1.0, 101), 10)


def active_counts(activations: np.ndarray, threshold: float) -> np.ndarray:
    """Per step, the number of muscles whose activation exceeds ``threshold``: ``[rows]``."""
    return (np.asarray(activations) > threshold).sum(axis=-1)


@dataclass(frozen=True)
class ActiveMuscles:
    """Active-muscle counts over thresholds.

    Attributes:
        thresholds: ``[K]`` activation thresholds.
        mean_active: ``[K]`` mean over steps of the number of active muscles.
        std_active: ``[K]`` its standard deviation over steps.
        report_threshold: the threshold reported on its own (default 5%).
        at_report: mean number of active muscles at ``report_threshold`` (computed exactly).
        n_muscles, n_steps: sizes of the data.
        label: free text (e.g. the task).
    """

    thresholds: np.ndarray
    mean_active: np.ndarray
    std_active: np.ndarray
    report_threshold: float
    at_report: float
    n_muscles: int
    n_steps: int
    label: str = ""

    def rows(self) -> list[dict[str, Any]]:
        return [
            {
                "label": self.label,
                "threshold": float(t),
                "mean_active": float(m),
                "std_active": float(s),
            }
            for t, m, s in zip(self.thresholds, self.mean_active, self.std_active, strict=True)
        ]

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "n_muscles": self.n_muscles,
            "n_steps": self.n_steps,
            "report_threshold": self.report_threshold,
            "at_report": self.at_report,
            "thresholds": self.thresholds,
            "mean_active": self.mean_active,
            "std_active": self.std_active,
        }

    def write_csv(self, path: str | os.PathLike) -> Path:
        return write_csv(path, self.rows())

    def write_json(self, path: str | os.PathLike) -> Path:
        return write_json(path, self)


def active_muscles_curve(
    activations: np.ndarray,
    thresholds: Sequence[float] | np.ndarray | None = None,
    *,
    report_threshold: float = REPORT_THRESHOLD,
    label: str = "",
) -> ActiveMuscles:
    """Mean (and std) number of active muscles per threshold for ``activations [rows, muscles]``."""
    x = np.asarray(activations)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"need a non-empty [rows, muscles] array, got shape {x.shape}")
    ths = default_thresholds() if thresholds is None else np.asarray(thresholds, dtype=np.float64)
    mean = np.empty(ths.size)
    std = np.empty(ths.size)
    for i, t in enumerate(ths):
        counts = active_counts(x, t)
        mean[i], std[i] = counts.mean(), counts.std()
    at = float(active_counts(x, report_threshold).mean())
    return ActiveMuscles(ths, mean, std, float(report_threshold), at, x.shape[1], x.shape[0], label)


def active_muscles(
    ds: RolloutDataset,
    field_name: str = MUSCLE_SIGNALS["excitation"],
    *,
    episodes: EpisodeSelection = None,
    thresholds: Sequence[float] | np.ndarray | None = None,
    report_threshold: float = REPORT_THRESHOLD,
    label: str = "",
) -> ActiveMuscles:
    """:func:`active_muscles_curve` of a dataset's muscle field over the selected episodes
    (``ctrl`` by default; a signal name, ``"excitation"`` or ``"activation"``, also works)."""
    return active_muscles_curve(
        ds.field(muscle_field(field_name), episodes),
        thresholds,
        report_threshold=report_threshold,
        label=label or str(ds.attrs.get("task", "")),
    )
