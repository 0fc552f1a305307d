"""Synergy dimensionality: PCA of joint positions, joint velocities and muscle activations.

The dimensionality of a signal is counted as in Todorov & Ghahramani (2004) and the paper (Figure
3C, Table 3): the number of principal components needed for the cumulative explained variance to
*exceed* 85%, the number needed to exceed 95%, and their mean. "Exceed" is strict (``>``), as the
paper's STAR Methods word it ("an explained variance higher than 85% and 95%"); ties are decided
with an absolute tolerance of 1e-9 so float round-off at an exact tie cannot flip the count
(``strict=False`` gives the ``>=`` reading). A count is always between 1 and the number of
components; a threshold never exceeded (e.g. 1.0 with ``strict=True``) counts all of them.

PCA here is the eigen-decomposition of the (ddof=1) covariance, accumulated in float64 over
blocks of rows so a 200k x 256 layer never needs an extra centred copy; component signs are fixed
so the largest-magnitude loading of each component is positive (as sklearn does).

Velocities: the reference recorded ``hand_vel = (next_obs - obs)[0:23] / 0.0025``, i.e. divided by
the simulation timestep instead of the 0.025 s control step, 10x too large. Explained-variance
ratios are invariant to scale, so this changes no count; we use the dataset's ``qvel`` by default,
and :func:`velocity_from` offers a correctly scaled finite difference of positions instead
(``scheme="forward"`` is the reference's per-control-step difference, which averages over the
step where MuJoCo's ``qvel`` is instantaneous, so counts can differ slightly).

Muscle activations: the reference's ``muscle_act`` (Figure 3B, "muscle synergies") was
``env.last_ctrl``, the excitation after the sigmoid muscle mapping, which our recorder calls
``ctrl``; that is the default (``muscle_signal="excitation"``). ``muscle_signal="activation"``
reads our ``muscle_act``, MuJoCo's activation state (the default before; see
:mod:`curriculum_rl.analysis.signals`).

Cross-task explained variance (Figure 5A/B, :func:`explained_variance_by`): the variance of one
task's data explained by another task's PCs is measured about the *other* task's PCA mean, as the
reference did (``about="other"``), so the reconstruction by no component explains nothing
(``EV(0) = 0``);
``about="own"`` divides by the data's variance about its own mean (the default before).

The paper's Table 3 caption says it was computed on Baoding-LV while the STAR Methods ("For the
Baoding-SV dataset, we also analyzed ... the same direction (Table 3)") say Baoding-SV; the code
here is dataset-agnostic, so pass whichever recording you mean.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.dataset import EpisodeSelection, RolloutDataset, write_csv, write_json
from curriculum_rl.analysis.signals import DEFAULT_MUSCLE_SIGNAL, muscle_field

DEFAULT_THRESHOLDS = (0.85, 0.95)
TIE_ATOL = 1e-9

Quantity = (
    str | tuple[str, slice | Sequence[int]] | Callable[[RolloutDataset, np.ndarray], np.ndarray]
)
"""A field name, a ``(field, columns)`` pair, or ``f(dataset, episode_indices) -> [rows, dims]``."""

DEFAULT_QUANTITIES: dict[str, Quantity] = {
    "position": "qpos",
    "velocity": "qvel",
    "muscle_activation": "ctrl",
}
EV_ABOUT = ("other", "own")


@dataclass(frozen=True)
class PCAResult:
    """A fitted PCA.

    Attributes:
        mean: ``[dims]`` mean of the fitted rows.
        components: ``[n_components, dims]`` orthonormal principal directions, best first.
        explained_variance: ``[n_components]`` variance along each direction (ddof=1).
        total_variance: the data's total variance (sum over all dims).
        n_samples: rows the PCA was fitted on.
    """

    mean: np.ndarray
    components: np.ndarray
    explained_variance: np.ndarray
    total_variance: float
    n_samples: int

    @property
    def n_components(self) -> int:
        return int(self.components.shape[0])

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        if self.total_variance <= 0:
            return np.zeros_like(self.explained_variance)
        return self.explained_variance / self.total_variance

    @property
    def cumulative(self) -> np.ndarray:
        """Cumulative explained-variance ratio, ``cumulative[k-1]`` for the first ``k`` PCs."""
        return np.cumsum(self.explained_variance_ratio)

    def transform(self, x: np.ndarray, n_components: int | None = None) -> np.ndarray:
        """Scores ``(x - mean) @ components[:n].T``."""
        comps = self.components[:n_components]
        return (np.asarray(x, dtype=np.float64) - self.mean) @ comps.T

    def inverse_transform(self, z: np.ndarray) -> np.ndarray:
        """Map scores on the first ``z.shape[-1]`` components back to the data space."""
        z = np.asarray(z, dtype=np.float64)
        return z @ self.components[: z.shape[-1]] + self.mean

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_samples": self.n_samples,
            "explained_variance_ratio": self.explained_variance_ratio,
            "cumulative": self.cumulative,
        }


def fit_pca(
    x: np.ndarray, n_components: int | None = None, *, block_rows: int = 65536
) -> PCAResult:
    """PCA of ``x [rows, dims]`` (float64 covariance + ``eigh``).

    Args:
        x: the data, one row per time step.
        n_components: keep only the first ``n`` components (ratios still refer to the total).
        block_rows: rows per block when accumulating the covariance.
    """
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[0] < 2:
        raise ValueError(f"need a [rows >= 2, dims] array, got shape {x.shape}")
    n, d = x.shape
    mean = x.mean(axis=0, dtype=np.float64)
    cov = np.zeros((d, d))
    for a in range(0, n, block_rows):
        block = x[a : a + block_rows].astype(np.float64) - mean
        cov += block.T @ block
    cov /= n - 1
    eigval, eigvec = np.linalg.eigh(cov)
    order = np.argsort(eigval)[::-1]
    eigval = np.clip(eigval[order], 0.0, None)
    comps = eigvec[:, order].T
    signs = np.sign(comps[np.arange(d), np.argmax(np.abs(comps), axis=1)])
    comps *= np.where(signs == 0, 1.0, signs)[:, None]
    k = d if n_components is None else min(int(n_components), d)
    return PCAResult(mean, comps[:k], eigval[:k], float(np.trace(cov)), n)


def count_components(
    cumulative: np.ndarray, threshold: float, *, strict: bool = True, atol: float = TIE_ATOL
) -> int:
    """Number of leading components whose cumulative explained variance exceeds ``threshold``.

    Args:
        cumulative: cumulative explained-variance ratios (non-decreasing, ending near 1).
        threshold: e.g. 0.85.
        strict: ``>`` (the paper's wording) rather than ``>=``.
        atol: tie tolerance; with ``strict`` the curve must exceed ``threshold + atol``.
    """
    cumulative = np.asarray(cumulative)
    hit = cumulative > threshold + atol if strict else cumulative >= threshold - atol
    idx = np.flatnonzero(hit)
    return int(idx[0] + 1) if idx.size else int(cumulative.size)


@dataclass(frozen=True)
class Dimensionality:
    """Component counts per threshold and their mean (the paper's dimensionality)."""

    thresholds: tuple[float, ...]
    counts: tuple[int, ...]
    explained_variance_ratio: np.ndarray
    n_samples: int

    @property
    def mean(self) -> float:
        return float(np.mean(self.counts))

    @property
    def cumulative(self) -> np.ndarray:
        return np.cumsum(self.explained_variance_ratio)

    def to_dict(self) -> dict[str, Any]:
        return {
            "thresholds": list(self.thresholds),
            "counts": list(self.counts),
            "mean": self.mean,
            "n_samples": self.n_samples,
            "explained_variance_ratio": self.explained_variance_ratio,
        }


def dimensionality(
    data: np.ndarray | PCAResult,
    thresholds: Sequence[float] = DEFAULT_THRESHOLDS,
    *,
    strict: bool = True,
) -> Dimensionality:
    """Counts of components for each threshold (and their mean) of ``data [rows, dims]``."""
    pca = data if isinstance(data, PCAResult) else fit_pca(data)
    cum = pca.cumulative
    counts = tuple(count_components(cum, t, strict=strict) for t in thresholds)
    return Dimensionality(
        tuple(float(t) for t in thresholds), counts, pca.explained_variance_ratio, pca.n_samples
    )


def explained_variance_by(pca: PCAResult, x: np.ndarray, *, about: str = "other") -> np.ndarray:
    """Variance of ``x`` explained by the first ``n`` components of another PCA, for every ``n``.

    ``EV(n) = 1 - sum ||x - x_hat_n||^2 / sum ||x - c||^2`` with
    ``x_hat_n = ((x - mu) C_n^T) C_n + mu``, ``mu`` and ``C`` the other PCA's mean and components
    (Figure 5's cross-task reconstruction), and ``c = mu`` (``about="other"``, the reference) or
    ``c = mean(x)`` (``about="own"``). Returns ``[n_components + 1]``, starting at ``n = 0``.
    """
    if about not in EV_ABOUT:
        raise ValueError(f"about must be one of {EV_ABOUT}, not {about!r}")
    x = np.asarray(x, dtype=np.float64)
    centred = x - pca.mean
    z2 = ((centred @ pca.components.T) ** 2).sum(axis=0)
    sse = (centred**2).sum() - np.concatenate([[0.0], np.cumsum(z2)])
    centre = pca.mean if about == "other" else x.mean(axis=0)
    total = ((x - centre) ** 2).sum()
    return 1.0 - np.clip(sse, 0.0, None) / total


def finite_difference(
    trajectories: Sequence[np.ndarray], dt: float, *, scheme: str = "central"
) -> list[np.ndarray]:
    """Per-episode time derivative: ``np.gradient`` (``"central"``) or ``"forward"`` differences.

    Forward differences drop each episode's last step (the reference had the next observation;
    a dataset does not).
    """
    if scheme == "central":
        return [np.gradient(np.asarray(x, np.float64), dt, axis=0) for x in trajectories]
    if scheme == "forward":
        return [np.diff(np.asarray(x, np.float64), axis=0) / dt for x in trajectories]
    raise ValueError(f"unknown scheme {scheme!r} (central | forward)")


def velocity_from(
    field_name: str = "qpos",
    dt: float = 0.025,
    *,
    columns: slice | Sequence[int] | None = None,
    scheme: str = "central",
) -> Callable[[RolloutDataset, np.ndarray], np.ndarray]:
    """A :data:`Quantity` that differentiates a position field episode by episode."""

    def velocity(ds: RolloutDataset, episodes: np.ndarray) -> np.ndarray:
        parts = finite_difference(
            ds.split(field_name, episodes, columns=columns), dt, scheme=scheme
        )
        return np.concatenate(parts)

    return velocity


def read_quantity(ds: RolloutDataset, quantity: Quantity, episodes: EpisodeSelection) -> np.ndarray:
    """Rows of a :data:`Quantity` over the selected episodes."""
    idx = ds.episode_indices(episodes)
    if callable(quantity):
        return np.asarray(quantity(ds, idx))
    if isinstance(quantity, tuple):
        name, columns = quantity
        return ds.field(name, idx, columns=columns)
    return ds.field(quantity, idx)


def quantity_available(ds: RolloutDataset, quantity: Quantity) -> bool:
    """Whether the field a :data:`Quantity` reads exists (callables are assumed to work)."""
    if callable(quantity):
        return True
    name = quantity[0] if isinstance(quantity, tuple) else quantity
    return name in ds.step_fields


@dataclass
class SynergyTable:
    """Dimensionality per quantity and episode group, laid out like the paper's Table 3.

    Attributes:
        thresholds: the explained-variance thresholds.
        results: ``results[quantity][group]``; groups are the condition values and ``"all"``.
    """

    thresholds: tuple[float, ...]
    results: dict[str, dict[str, Dimensionality]] = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
        """One row per threshold plus ``"average"``; columns ``<quantity>/<group>``."""
        out: list[dict[str, Any]] = []
        labels = [f"{t:g}" for t in self.thresholds] + ["average"]
        for i, label in enumerate(labels):
            row: dict[str, Any] = {"threshold": label}
            for q, groups in self.results.items():
                for g, dim in groups.items():
                    row[f"{q}/{g}"] = dim.counts[i] if i < len(dim.counts) else dim.mean
            out.append(row)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "thresholds": list(self.thresholds),
            "results": {
                q: {g: d.to_dict() for g, d in gs.items()} for q, gs in self.results.items()
            },
        }

    def write_csv(self, path: str | os.PathLike) -> Path:
        return write_csv(path, self.rows())

    def write_json(self, path: str | os.PathLike) -> Path:
        return write_json(path, self)


def synergy_table(
    ds: RolloutDataset,
    quantities: Mapping[str, Quantity] | None = None,
    *,
    condition_field: str | None = "condition",
    episodes: EpisodeSelection = None,
    thresholds: Sequence[float] = DEFAULT_THRESHOLDS,
    strict: bool = True,
    overall: str = "all",
    muscle_signal: str = DEFAULT_MUSCLE_SIGNAL,
) -> SynergyTable:
    """Dimensionality of each quantity, per condition and over all selected episodes.

    Args:
        ds: the rollout dataset.
        quantities: ``{label: Quantity}``; default position ``qpos``, velocity ``qvel``, muscle
            activation ``ctrl`` (see ``muscle_signal``). Missing fields are skipped.
        condition_field: per-episode field to group by; ``None`` (or absent) for overall only.
        episodes: restrict to these episodes first.
        thresholds, strict: see :func:`dimensionality`.
        overall: the name of the all-episodes group (the paper's "Both").
        muscle_signal: with the default quantities, ``"excitation"`` (``ctrl``, the reference's
            ``muscle_act``) or ``"activation"`` (``muscle_act``, MuJoCo's activation state).
    """
    if quantities is None:
        quantities = {**DEFAULT_QUANTITIES, "muscle_activation": muscle_field(muscle_signal)}
    quantities = dict(quantities)
    idx = ds.episode_indices(episodes)
    groups: dict[str, np.ndarray] = {}
    if condition_field is not None and condition_field in ds.episode_fields:
        groups.update(ds.groups(condition_field, idx))
    groups[overall] = idx
    table = SynergyTable(tuple(float(t) for t in thresholds))
    for label, quantity in quantities.items():
        if not quantity_available(ds, quantity):
            continue
        table.results[label] = {
            g: dimensionality(read_quantity(ds, quantity, sel), thresholds, strict=strict)
            for g, sel in groups.items()
        }
    return table
