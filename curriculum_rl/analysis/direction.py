"""Rotation-direction decoding from pose PCs (Figure 4D).

PCA of the joint positions over all selected episodes; for each group of PCs (default 0-2, 5-7,
12-14, 20-22: the reference's ranges ``(0, 3), (5, 8), (12, 15), (20, 23)`` as half-open slices),
one sample per episode is its ``T x 3`` score trajectory flattened time-major and zero-padded to
the longest episode; ``LogisticRegression(max_iter=10000)`` on these unscaled features with
``KFold(5, shuffle=True, random_state=42)``, as the reference; mean accuracy over folds
(``standardize=True``: standardised in each training fold, the default before).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.dataset import EpisodeSelection, RolloutDataset, write_csv, write_json
from curriculum_rl.analysis.decoding import N_SPLITS, RANDOM_STATE, Score, logistic_decoding
from curriculum_rl.analysis.synergies import Quantity, fit_pca, read_quantity

DEFAULT_PC_GROUPS = ((0, 3), (5, 8), (12, 15), (20, 23))


@dataclass
class DirectionDecoding:
    """Direction-decoding accuracy per group of pose PCs.

    Attributes:
        groups: ``(start, stop)`` half-open PC ranges.
        scores: one :class:`Score` per group (NaN where the PCA has too few components).
        n_episodes: samples.
        chance: the majority-class rate.
    """

    groups: tuple[tuple[int, int], ...]
    scores: list[Score]
    n_episodes: int
    chance: float

    @property
    def labels(self) -> list[str]:
        return [f"PC {a + 1}-{b}" for a, b in self.groups]

    def rows(self) -> list[dict[str, Any]]:
        return [
            {
                "pcs": label,
                "start": a,
                "stop": b,
                "mean": s.mean,
                "std": s.std,
                "chance": self.chance,
                "n_episodes": self.n_episodes,
            }
            for label, (a, b), s in zip(self.labels, self.groups, self.scores, strict=True)
        ]

    def to_dict(self) -> dict[str, Any]:
        return {"chance": self.chance, "n_episodes": self.n_episodes, "groups": self.rows()}

    def write_csv(self, path: str | os.PathLike) -> Path:
        return write_csv(path, self.rows())

    def write_json(self, path: str | os.PathLike) -> Path:
        return write_json(path, self)


def direction_decoding(
    ds: RolloutDataset,
    *,
    position: Quantity = "qpos",
    condition_field: str = "condition",
    pc_groups: Sequence[tuple[int, int]] = DEFAULT_PC_GROUPS,
    episodes: EpisodeSelection = None,
    pad_to: int | None = None,
    n_splits: int = N_SPLITS,
    random_state: int | None = RANDOM_STATE,
    standardize: bool = False,
    max_iter: int = 10_000,
) -> DirectionDecoding:
    """Decode the per-episode condition from flattened trajectories of groups of pose PCs."""
    idx = ds.episode_indices(episodes)
    pos = read_quantity(ds, position, idx)
    pca = fit_pca(pos)
    lengths = ds.episode_lengths[idx]
    if len(pos) != lengths.sum():
        raise ValueError("the position quantity must give one row per step")
    scores_all = pca.transform(pos)
    per_episode = np.split(scores_all, np.cumsum(lengths)[:-1])
    t_max = int(lengths.max()) if pad_to is None else int(pad_to)
    labels = ds.episode_field(condition_field, idx)
    _, counts = np.unique(labels, return_counts=True)
    results = []
    for a, b in pc_groups:
        if b > pca.n_components:
            results.append(Score("accuracy", np.full((1, 1), np.nan)))
            continue
        feats = np.zeros((len(idx), t_max * (b - a)))
        for i, z in enumerate(per_episode):
            flat = z[:t_max, a:b].reshape(-1)
            feats[i, : flat.size] = flat
        results.append(
            logistic_decoding(
                feats,
                labels,
                n_splits=n_splits,
                shuffle=True,
                random_state=random_state,
                stratified=False,
                standardize=standardize,
                max_iter=max_iter,
            )
        )
    chance = float(counts.max() / counts.sum()) if counts.size else float("nan")
    return DirectionDecoding(
        tuple((int(a), int(b)) for a, b in pc_groups), results, len(idx), chance
    )
