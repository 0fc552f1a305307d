"""UMAP embeddings of each layer's activity (Figure 6A), coloured by condition and phase.

As the reference: per layer, the rows of the steps after step 13 of each selected episode
(``after_step``; steps counted from 0, so the first 14 steps, the catch transient, are left out),
a PCA to 25 components (fewer if the layer is narrower), then UMAP to 3D
(``umap.UMAP(n_components=3, random_state=42)`` with umap-learn's other defaults: 15 neighbours,
``min_dist`` 0.1, euclidean). Every point is one time step. The ``action`` layer is read clipped
to ``[-1, 1]``, as the reference recorded it (see :mod:`curriculum_rl.analysis.signals`).

Colours: the episode's condition (e.g. cw / ccw), and the phase. The phase is the target angle
of a rotation task when the dataset records per-episode ``start_angle`` and ``period`` (Baoding:
``theta(t) = theta_0 + s 2 pi t dt / T`` with ``s`` = +1 ccw, -1 cw, 0 hold, wrapped to
``[0, 2 pi)``; an infinite period keeps it at the start angle), else the time in the episode.

Separation of the conditions in each embedding is summarised by the silhouette score of the
condition labels (-1..1; near 0: the conditions are mixed), where there are two or more.

Bounded time: UMAP's cost grows with the rows it embeds (this project's 2-core VM: about 6 s per
layer for 5,000 rows, plus ~8 s of numba compilation once per process), so ``max_rows``
(default 5,000) caps each layer's rows by embedding a random subset of whole episodes, drawn in
turn from each condition. umap-learn is an optional dependency (``pip install
'curriculum-rl[analysis]'``); without it :func:`embed_layers` raises :class:`UMAPMissing`.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.dataset import EpisodeSelection, RolloutDataset, write_json
from curriculum_rl.analysis.signals import read_layer
from curriculum_rl.analysis.synergies import fit_pca

DEFAULT_LAYERS = ("observation", "lstm_c", "lstm_out", "layer_1", "layer_2", "action")
N_PCA = 25
AFTER_STEP = 13
MAX_ROWS = 5_000
RANDOM_STATE = 42
ROTATION_SIGN = {"ccw": 1.0, "cw": -1.0, "hold": 0.0}
INSTALL_HINT = "pip install 'curriculum-rl[analysis]' (or umap-learn>=0.5)"


class UMAPMissing(ImportError):
    """umap-learn is not installed."""


def require_umap() -> Any:
    """The ``umap`` module, or :class:`UMAPMissing` with the install hint."""
    try:
        import umap
    except ImportError as exc:
        raise UMAPMissing(f"umap-learn is not installed ({INSTALL_HINT})") from exc
    return umap


@dataclass
class LayerEmbedding:
    """One layer's 3D embedding.

    Attributes:
        layer: the field.
        embedding: ``[rows, 3]`` UMAP coordinates.
        n_pca: PCA components fed to UMAP.
        pca_explained: fraction of the layer's variance in those components.
        silhouette: silhouette score of the condition labels in the embedding (NaN: one label).
        seconds: wall time of PCA + UMAP.
    """

    layer: str
    embedding: np.ndarray
    n_pca: int
    pca_explained: float
    silhouette: float
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "layer": self.layer,
            "n_pca": self.n_pca,
            "pca_explained": self.pca_explained,
            "silhouette": self.silhouette,
            "seconds": self.seconds,
        }


@dataclass
class UMAPResult:
    """Embeddings of several layers over the same rows.

    Attributes:
        episodes: ``[rows]`` episode index of each row.
        steps: ``[rows]`` step of each row within its episode (0-based).
        condition: ``[rows]`` condition label of each row (``""`` without a condition field).
        phase: ``[rows]`` the phase colour (see the module doc).
        phase_label: what ``phase`` is (``"target angle (rad)"`` or ``"time (s)"``).
        layers: ``{layer: LayerEmbedding}``.
        params: the settings used.
    """

    episodes: np.ndarray
    steps: np.ndarray
    condition: np.ndarray
    phase: np.ndarray
    phase_label: str
    layers: dict[str, LayerEmbedding] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def cyclic_phase(self) -> bool:
        return self.phase_label.startswith("target angle")

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.params,
            "rows": int(self.episodes.size),
            "n_episodes": int(np.unique(self.episodes).size),
            "conditions": sorted(set(self.condition.tolist())),
            "phase": self.phase_label,
            "layers": {k: v.to_dict() for k, v in self.layers.items()},
        }

    def write(self, path: str | os.PathLike) -> Path:
        """Coordinates and row labels as compressed ``.npz`` (one ``<layer>`` array each)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v.embedding.astype(np.float32) for k, v in self.layers.items()}
        np.savez_compressed(
            path,
            episode=self.episodes,
            step=self.steps,
            condition=self.condition.astype(str),
            phase=self.phase,
            **arrays,
        )
        return path

    def write_json(self, path: str | os.PathLike) -> Path:
        return write_json(path, self)


def choose_episodes(
    lengths: np.ndarray,
    labels: np.ndarray,
    max_rows: int | None,
    *,
    after_step: int = AFTER_STEP,
    seed: int = 0,
) -> np.ndarray:
    """Positions (into ``lengths``) of the episodes to embed: all whose steps after
    ``after_step`` fit in ``max_rows``, else a random subset drawn in turn from each label
    (at least one episode), in ascending order."""
    rows = np.clip(np.asarray(lengths) - (after_step + 1), 0, None)
    usable = np.flatnonzero(rows > 0)
    if max_rows is None or rows[usable].sum() <= max_rows:
        return usable
    rng = np.random.default_rng(seed)
    queues = [list(rng.permutation(usable[labels[usable] == v])) for v in np.unique(labels[usable])]
    chosen: list[int] = []
    total = 0
    while any(queues):
        for queue in queues:
            if not queue:
                continue
            e = queue.pop(0)
            if chosen and total + rows[e] > max_rows:
                return np.sort(np.array(chosen))
            chosen.append(int(e))
            total += int(rows[e])
    return np.sort(np.array(chosen))


def phase_of(
    ds: RolloutDataset, idx: np.ndarray, steps: np.ndarray, rows_per_episode: np.ndarray
) -> tuple[np.ndarray, str]:
    """Per-row phase (see the module doc) and its label."""
    dt = float(ds.attrs.get("control_dt") or 1.0)
    names = set(ds.episode_fields)
    if {"start_angle", "period"} <= names:
        start = np.repeat(ds.episode_field("start_angle", idx).astype(np.float64), rows_per_episode)
        period = np.repeat(ds.episode_field("period", idx).astype(np.float64), rows_per_episode)
        sign = np.ones(idx.size)
        if "condition" in names:
            conds = ds.episode_field("condition", idx)
            sign = np.array([ROTATION_SIGN.get(str(c), 1.0) for c in conds])
        sign = np.repeat(sign, rows_per_episode)
        speed = np.where(np.isfinite(period) & (period > 0), 2 * math.pi / period, 0.0)
        return np.mod(start + sign * speed * steps * dt, 2 * math.pi), "target angle (rad)"
    return steps * dt, "time (s)"


def _silhouette(embedding: np.ndarray, labels: np.ndarray, seed: int) -> float:
    if np.unique(labels).size < 2:
        return float("nan")
    from sklearn.metrics import silhouette_score

    n = min(labels.size, 4000)
    return float(silhouette_score(embedding, labels, sample_size=n, random_state=seed))


def embed_layer(
    x: np.ndarray,
    *,
    n_pca: int = N_PCA,
    n_neighbors: int = 15,
    min_dist: float = 0.1,
    random_state: int | None = RANDOM_STATE,
) -> tuple[np.ndarray, int, float]:
    """PCA of ``x [rows, d]`` to ``n_pca`` components, then UMAP to 3D: ``(embedding, k, ev)``."""
    umap = require_umap()
    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    pca = fit_pca(x)
    k = min(n_pca, pca.n_components)
    scores = pca.transform(x, k).astype(np.float32)
    model = umap.UMAP(
        n_components=3, n_neighbors=n_neighbors, min_dist=min_dist, random_state=random_state
    )
    with warnings.catch_warnings():  # random_state forces one thread; sklearn API notices
        warnings.simplefilter("ignore", category=UserWarning)
        warnings.simplefilter("ignore", category=FutureWarning)
        embedding = model.fit_transform(scores)
    return np.asarray(embedding, dtype=np.float64), k, float(pca.cumulative[k - 1])


def embed_layers(
    ds: RolloutDataset,
    layers: Sequence[str] = DEFAULT_LAYERS,
    *,
    episodes: EpisodeSelection = None,
    condition_field: str | None = "condition",
    n_pca: int = N_PCA,
    after_step: int = AFTER_STEP,
    max_rows: int | None = MAX_ROWS,
    n_neighbors: int = 15,
    min_dist: float = 0.1,
    random_state: int | None = RANDOM_STATE,
    seed: int = 0,
    clip_action: bool = True,
) -> UMAPResult:
    """UMAP embedding of every layer present (absent ones are skipped), over the same rows.

    Args:
        ds: the dataset.
        layers: per-step fields to embed.
        episodes: restrict to these episodes first.
        condition_field: per-episode label to colour and score by (``None``: none).
        n_pca: PCA components before UMAP (25 in the reference).
        after_step: keep steps ``> after_step`` (0-based; 13 in the reference).
        max_rows: rows per layer at most (whole episodes, see :func:`choose_episodes`).
        n_neighbors, min_dist, random_state: UMAP's settings.
        seed: for the episode subset and the silhouette's sample.
        clip_action: read the ``action`` layer clipped to ``[-1, 1]`` (reference).
    """
    require_umap()
    idx = ds.episode_indices(episodes)
    has_labels = condition_field is not None and condition_field in ds.episode_fields
    if has_labels:
        labels = ds.episode_field(condition_field, idx).astype(str)
    else:
        labels = np.full(idx.size, "")
    pick = choose_episodes(
        ds.episode_lengths[idx], labels, max_rows, after_step=after_step, seed=seed
    )
    if pick.size == 0:
        raise ValueError(f"no episode of {ds.path} is longer than {after_step + 1} steps")
    chosen = idx[pick]
    steps = ds.row_step(chosen)
    keep = steps > after_step
    owner = np.repeat(np.arange(chosen.size), ds.episode_lengths[chosen])
    per_episode = np.bincount(owner[keep], minlength=chosen.size)
    phase, phase_label = phase_of(ds, chosen, steps[keep], per_episode)
    row_labels = np.repeat(labels[pick], per_episode)
    result = UMAPResult(
        np.repeat(chosen, per_episode),
        steps[keep],
        row_labels,
        phase,
        phase_label,
        params={
            "n_pca": n_pca,
            "after_step": after_step,
            "max_rows": max_rows,
            "n_neighbors": n_neighbors,
            "min_dist": min_dist,
            "random_state": random_state,
            "condition_field": condition_field if has_labels else None,
        },
    )
    for layer in layers:
        if layer not in ds.step_fields:
            continue
        t0 = time.perf_counter()
        x = read_layer(ds, layer, chosen, clip=clip_action)[keep]
        emb, k, ev = embed_layer(
            x, n_pca=n_pca, n_neighbors=n_neighbors, min_dist=min_dist, random_state=random_state
        )
        sil = _silhouette(emb, row_labels, seed)
        result.layers[layer] = LayerEmbedding(layer, emb, k, ev, sil, time.perf_counter() - t0)
    return result
