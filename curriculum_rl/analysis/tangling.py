"""Trajectory tangling Q (Russo et al. 2018; the paper's Equations 3-4, Figure 6A-B).

For one trajectory ``x [T, d]``::

    Q(t) = max_t' ||x'(t) - x'(t')||^2 / (||x(t) - x(t')||^2 + eps)

with ``x' = np.gradient(x, axis=0) * frequency`` (central differences, one-sided at the ends; 40 Hz
for Baoding, i.e. per second) and ``eps = 1e-10`` as in the paper and reference (Russo used 0.1
times the data's total variance; pass ``eps`` to follow him). High Q means similar states with
dissimilar derivatives: trajectories that cross.

Per layer (Equation 4), as the reference did: fit a PCA on all rows of that layer in the selected
episodes, project each episode on the first 8 components, compute Q(t) per episode, average over
``t`` (the per-episode value of Figure 6B), then over episodes. The reference fit PCA(25) and kept
the first 8, which is the same subspace as fitting 8. Equation 4 as written pools all ``M x N``
time steps; with equal episode lengths the two agree, otherwise both are reported
(``mean`` = mean of episode means, ``pooled_mean`` = Equation 4). The ``action`` layer is read
clipped to ``[-1, 1]``, as the reference recorded it (``clip_action=False``: the raw mean).

Cost: one ``T x T`` block per episode (200 x 200 is trivial); longer trajectories are processed in
row blocks so at most ``block_elems`` pairwise entries exist at once (``scipy``'s ``cdist``,
about 10x faster than numpy broadcasting: ~1 ms per 200-step episode).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.dataset import EpisodeSelection, RolloutDataset, write_csv, write_json
from curriculum_rl.analysis.extra import required_for
from curriculum_rl.analysis.signals import read_layer
from curriculum_rl.analysis.synergies import PCAResult, fit_pca

with required_for("tangling (curriculum_rl.analysis.tangling)"):
    from scipy.spatial.distance import cdist

EPS = 1e-10
FREQUENCY = 40.0
N_COMPONENTS = 8
DEFAULT_LAYERS = ("observation", "lstm_c", "lstm_out", "layer_1", "layer_2", "action")


def trajectory_tangling(
    x: np.ndarray,
    *,
    frequency: float = FREQUENCY,
    eps: float = EPS,
    block_elems: int = 4_000_000,
) -> np.ndarray:
    """Q(t) for every time step of one trajectory ``x [T, d]`` (``[T]``)."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    t = x.shape[0]
    if t < 2:
        return np.zeros(t)
    dx = np.gradient(x, axis=0) * frequency
    q = np.empty(t)
    # cdist sums squared differences directly; the expansion ||a||^2 + ||b||^2 - 2ab would lose
    # near-identical states to cancellation, which matters with eps = 1e-10 in the denominator.
    rows = max(1, block_elems // t)
    for a in range(0, t, rows):
        b = min(t, a + rows)
        num = cdist(dx[a:b], dx, "sqeuclidean")
        den = cdist(x[a:b], x, "sqeuclidean") + eps
        q[a:b] = (num / den).max(axis=1)
    return q


def episode_tangling(x: np.ndarray, *, frequency: float = FREQUENCY, eps: float = EPS) -> float:
    """Mean of Q(t) over one trajectory."""
    return float(trajectory_tangling(x, frequency=frequency, eps=eps).mean())


@dataclass
class TanglingResult:
    """Tangling of one layer.

    Attributes:
        layer: the field.
        episodes: the episode indices.
        per_episode: ``[E]`` mean Q(t) of each episode.
        pooled_mean: Equation 4, the mean of Q(t) over all time steps of all episodes.
        n_components: PCs the trajectories were projected on.
        explained_variance: fraction of the layer's variance in those PCs.
    """

    layer: str
    episodes: np.ndarray
    per_episode: np.ndarray
    pooled_mean: float
    n_components: int
    explained_variance: float

    @property
    def mean(self) -> float:
        """Mean over episodes of the per-episode values (the reference's score)."""
        return float(np.mean(self.per_episode)) if self.per_episode.size else float("nan")

    @property
    def sem(self) -> float:
        n = self.per_episode.size
        return float(self.per_episode.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")

    def to_dict(self) -> dict[str, Any]:
        return {
            "layer": self.layer,
            "mean": self.mean,
            "sem": self.sem,
            "pooled_mean": self.pooled_mean,
            "n_components": self.n_components,
            "explained_variance": self.explained_variance,
            "episodes": self.episodes,
            "per_episode": self.per_episode,
        }


def layer_tangling(
    ds: RolloutDataset,
    layer: str,
    *,
    episodes: EpisodeSelection = None,
    n_components: int = N_COMPONENTS,
    frequency: float = FREQUENCY,
    eps: float = EPS,
    pca: PCAResult | None = None,
    clip_action: bool = True,
) -> TanglingResult:
    """Tangling of one per-step field, projected on its first ``n_components`` PCs.

    Args:
        ds: the dataset.
        layer: the field (``"lstm_c"``, ``"observation"``, ...).
        episodes: the episodes to score (and, unless ``pca`` is given, to fit the PCA on).
        n_components: dimensions kept (8 in the paper); fewer if the field is narrower.
        frequency: control frequency in Hz, the derivative's time unit.
        eps: the denominator's regulariser.
        pca: a PCA fitted elsewhere (e.g. on another selection) to project with instead.
        clip_action: read the ``action`` layer clipped to ``[-1, 1]`` (reference).
    """
    idx = ds.episode_indices(episodes)
    data = read_layer(ds, layer, idx, clip=clip_action)
    data = data.reshape(data.shape[0], -1)
    if pca is None:
        pca = fit_pca(data)
    k = min(n_components, pca.n_components)
    scores = pca.transform(data, k)
    bounds = np.cumsum(ds.episode_lengths[idx])[:-1]
    qs = [trajectory_tangling(z, frequency=frequency, eps=eps) for z in np.split(scores, bounds)]
    per_episode = np.array([q.mean() for q in qs])
    pooled = float(np.concatenate(qs).mean()) if qs else float("nan")
    return TanglingResult(layer, idx, per_episode, pooled, k, float(pca.cumulative[k - 1]))


def tangling_by_layer(
    ds: RolloutDataset,
    layers: Sequence[str] = DEFAULT_LAYERS,
    *,
    episodes: EpisodeSelection = None,
    n_components: int = N_COMPONENTS,
    frequency: float = FREQUENCY,
    eps: float = EPS,
    clip_action: bool = True,
) -> dict[str, TanglingResult]:
    """:func:`layer_tangling` for each layer present in the dataset (absent ones are skipped)."""
    return {
        layer: layer_tangling(
            ds,
            layer,
            episodes=episodes,
            n_components=n_components,
            frequency=frequency,
            eps=eps,
            clip_action=clip_action,
        )
        for layer in layers
        if layer in ds.step_fields
    }


def tangling_rows(results: dict[str, TanglingResult]) -> list[dict[str, Any]]:
    """One CSV row per layer (mean, SEM, pooled mean)."""
    return [
        {
            "layer": r.layer,
            "mean": r.mean,
            "sem": r.sem,
            "pooled_mean": r.pooled_mean,
            "n_episodes": int(r.per_episode.size),
            "n_components": r.n_components,
            "explained_variance": r.explained_variance,
        }
        for r in results.values()
    ]


def episode_rows(results: dict[str, TanglingResult]) -> list[dict[str, Any]]:
    """One row per episode with each layer's mean Q (the points of Figure 6B's scatters)."""
    table: dict[int, dict[str, Any]] = {}
    for r in results.values():
        for e, q in zip(r.episodes, r.per_episode, strict=True):
            table.setdefault(int(e), {"episode": int(e)})[r.layer] = float(q)
    return [table[e] for e in sorted(table)]


def write_tangling(
    results: dict[str, TanglingResult], path: str | os.PathLike, *, per_episode: bool = False
) -> Path:
    """Write the results: ``.csv`` gives one row per layer (or per episode, with
    ``per_episode=True``); any other suffix gives JSON with everything."""
    if str(path).endswith(".csv"):
        return write_csv(path, episode_rows(results) if per_episode else tangling_rows(results))
    return write_json(path, results)
