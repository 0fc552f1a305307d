"""Linear and logistic decoding of task parameters and states from the policy's layers (Figure 6C).

Per-layer decoding (reference protocol, one row per time step):

- continuous targets (per-episode parameters such as ``mass_1`` broadcast to every step, or
  per-step states such as joint positions): ``LinearRegression``, ``KFold(5, shuffle=True,
  random_state=42)``, R^2 on each held-out fold. A multi-output target gets one R^2 per output per
  fold; a fold's score is their mean (= sklearn's ``uniform_average``, what the reference's
  ``cross_val_score`` reported), and the result is mean +- std (``ddof=0``) over folds.
- the condition (e.g. rotation direction): ``LogisticRegression(max_iter=10000)`` with
  ``StratifiedKFold(5, shuffle=True, random_state=42)`` as in the reference, accuracy per fold
  (``shuffle=False``: unshuffled stratified folds, the default before).

Rows from the same episode are strongly correlated, so shuffled per-step folds put steps of every
episode in both the training and the test folds: any per-episode constant visible in a layer then
"decodes" a per-episode parameter (with E episodes, an unrelated parameter can reach R^2 ~ c/E).
That is the reference protocol and our default; ``group_by_episode=True`` holds out whole
episodes instead (folds of shuffled episodes), the stricter test of generalisation.

Inputs, as the reference used them: the recorded layers as they are (observation before
normalisation, LSTM states, hidden layers) and the action clipped to ``[-1, 1]`` (sb3's
``predict`` output, see :mod:`curriculum_rl.analysis.signals`; ``clip_action=False`` for the raw
mean), unscaled. Least squares R^2 does not depend on the inputs' scale; the logistic decoder's
L2 penalty does, and L-BFGS converges more slowly on unscaled activations. ``standardize=True``
(the default before) standardises the inputs inside each training fold instead
(``StandardScaler`` in the pipeline, no leakage).

Cost on a 1,000 x 200-step dataset (this 2-core VM): the regressions for 7 layers take ~20 s
(all continuous targets share one least-squares solve per fold). The per-step logistic decoder
dominates: at 20,000 rows (the CLI's ``max_rows``) ~100 s per 256-wide layer with three
conditions (the step-01 policy on ``02_speed_30_rp``; ~90 s standardised), ~1 s with two well
separated ones; its cost grows with the rows, so ``max_rows`` bounds it.

Direction decoding from pose PCs lives in :mod:`curriculum_rl.analysis.direction`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.dataset import EpisodeSelection, RolloutDataset, write_csv, write_json
from curriculum_rl.analysis.extra import required_for
from curriculum_rl.analysis.signals import read_layer
from curriculum_rl.analysis.synergies import Quantity, quantity_available, read_quantity

DEFAULT_LAYERS = ("observation", "lstm_h", "lstm_c", "lstm_out", "layer_1", "layer_2", "action")
DEFAULT_EPISODE_TARGETS = (
    "mass_1",
    "mass_2",
    "size_1",
    "size_2",
    "friction_0",
    "friction_1",
    "friction_2",
    "x_radius",
    "y_radius",
)
DEFAULT_STEP_TARGETS: dict[str, Quantity] = {"joint_position": "qpos", "joint_velocity": "qvel"}
RANDOM_STATE = 42
N_SPLITS = 5
NEEDED_BY = "decoding (curriculum_rl.analysis.decoding)"  # of scikit-learn and threadpoolctl


@dataclass(frozen=True)
class Score:
    """Cross-validated scores of one decoder.

    Attributes:
        metric: ``"r2"`` or ``"accuracy"``.
        fold_scores: ``[folds, outputs]`` (one output for accuracy and scalar targets).
    """

    metric: str
    fold_scores: np.ndarray

    @property
    def per_fold(self) -> np.ndarray:
        """Each fold's score, averaged over outputs."""
        return self.fold_scores.mean(axis=1)

    @property
    def mean(self) -> float:
        return float(self.per_fold.mean())

    @property
    def std(self) -> float:
        return float(self.per_fold.std())

    @property
    def per_output_mean(self) -> np.ndarray:
        return self.fold_scores.mean(axis=0)

    @property
    def per_output_std(self) -> np.ndarray:
        return self.fold_scores.std(axis=0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "metric": self.metric,
            "mean": self.mean,
            "std": self.std,
            "per_output_mean": self.per_output_mean,
            "fold_scores": self.fold_scores,
        }


NAN_SCORE = Score("r2", np.full((1, 1), np.nan))


def group_folds(
    groups: np.ndarray, n_splits: int = N_SPLITS, random_state: int | None = RANDOM_STATE
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(train, test)`` row indices holding out whole groups (e.g. episodes), groups shuffled."""
    groups = np.asarray(groups)
    unique = np.random.default_rng(random_state).permutation(np.unique(groups))
    if unique.size < n_splits:
        raise ValueError(f"{unique.size} groups cannot make {n_splits} folds")
    rows = np.arange(groups.size)
    out = []
    for held_out in np.array_split(unique, n_splits):
        test = np.isin(groups, held_out)
        out.append((rows[~test], rows[test]))
    return out


def _small_problem_threads(x: np.ndarray) -> Any:
    """Single-threaded BLAS for small fits: on few (shared) cores, OpenBLAS threading makes
    an 800 x 600 logistic fit 10-25x slower; large fits keep the default."""
    from contextlib import nullcontext

    with required_for(NEEDED_BY):
        from threadpoolctl import threadpool_limits

    return threadpool_limits(1) if x.size < 5_000_000 else nullcontext()


def _gram_ols_predictions(
    x: np.ndarray, y: np.ndarray, folds: list[tuple[np.ndarray, np.ndarray]]
) -> list[np.ndarray]:
    """Held-out predictions of ordinary least squares with intercept, for every fold.

    Equal to ``LinearRegression`` (the minimum-norm least-squares solution) but from per-fold
    sufficient statistics: the training Gram matrix of a fold is the total minus the fold's own,
    so the data is traversed once instead of once per fold. Inputs are centred on their global
    mean first so the per-fold centring does not cancel catastrophically.
    """
    x = x - x.mean(axis=0)
    y = y - y.mean(axis=0)
    stats = [(len(t), x[t].sum(0), y[t].sum(0), x[t].T @ x[t], x[t].T @ y[t]) for _, t in folds]
    total = [sum(parts) for parts in zip(*stats, strict=True)]
    preds = []
    for (_, test), fold in zip(folds, stats, strict=True):
        n, sx, sy, gxx, gxy = (t - f for t, f in zip(total, fold, strict=True))
        mx, my = sx / n, sy / n
        cxx = gxx - n * np.outer(mx, mx)
        cxy = gxy - n * np.outer(mx, my)
        beta = np.linalg.lstsq(cxx, cxy, rcond=None)[0]
        preds.append((x[test] - mx) @ beta + my)
    return preds


def linear_decoding(
    x: np.ndarray,
    y: np.ndarray,
    *,
    n_splits: int = N_SPLITS,
    random_state: int | None = RANDOM_STATE,
    groups: np.ndarray | None = None,
    solver: str = "gram",
) -> Score:
    """R^2 of linear regression from ``x [rows, d]`` to ``y [rows]`` or ``[rows, k]``.

    Args:
        x, y: inputs and targets (a multi-output ``y`` gets one R^2 per output).
        n_splits, random_state: ``KFold(n_splits, shuffle=True, random_state)``.
        groups: e.g. the episode of each row: hold out whole groups instead.
        solver: ``"gram"`` (default; least squares from per-fold Gram matrices, ~10x faster on
            200k rows, same answer to ~1e-9) or ``"sklearn"`` (``LinearRegression`` per fold).
    """
    with required_for(NEEDED_BY):
        from sklearn.metrics import r2_score
        from sklearn.model_selection import KFold

    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    y2 = np.asarray(y, dtype=np.float64).reshape(len(y), -1)
    if groups is None:
        folds = list(KFold(n_splits, shuffle=True, random_state=random_state).split(x))
    else:
        folds = group_folds(groups, n_splits, random_state)
    if solver == "gram":
        preds = _gram_ols_predictions(x, y2, folds)
        y2 = y2 - y2.mean(axis=0)  # the predictions are in the globally centred frame
    elif solver == "sklearn":
        with required_for(NEEDED_BY):
            from sklearn.linear_model import LinearRegression

        with _small_problem_threads(x):
            preds = [LinearRegression().fit(x[tr], y2[tr]).predict(x[te]) for tr, te in folds]
    else:
        raise ValueError(f"solver must be 'gram' or 'sklearn', not {solver!r}")
    scores = [
        r2_score(y2[test], pred, multioutput="raw_values")
        for (_, test), pred in zip(folds, preds, strict=True)
    ]
    return Score("r2", np.array(scores))


def _logistic(standardize: bool, max_iter: int) -> Any:
    with required_for(NEEDED_BY):
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

    model = LogisticRegression(max_iter=max_iter)
    return make_pipeline(StandardScaler(), model) if standardize else model


def logistic_decoding(
    x: np.ndarray,
    labels: np.ndarray,
    *,
    n_splits: int = N_SPLITS,
    shuffle: bool = True,
    random_state: int | None = RANDOM_STATE,
    stratified: bool = True,
    standardize: bool = False,
    max_iter: int = 10_000,
    groups: np.ndarray | None = None,
) -> Score:
    """Accuracy of ``LogisticRegression`` on ``x [rows, d]`` for ``labels [rows]``.

    Defaults are the reference's: ``StratifiedKFold(n_splits, shuffle=True, random_state=42)``
    on unscaled inputs. ``shuffle=False`` gives unshuffled folds, ``stratified=False`` plain
    ``KFold``, ``standardize=True`` a ``StandardScaler`` fitted in each training fold, and
    ``groups`` folds holding out whole groups (shuffled with ``random_state``).
    """
    with required_for(NEEDED_BY):
        from sklearn.model_selection import KFold, StratifiedKFold

    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    labels = np.asarray(labels)
    if np.unique(labels).size < 2:
        return Score("accuracy", np.full((1, 1), np.nan))
    if groups is not None:
        folds = group_folds(groups, n_splits, random_state)
    else:
        kind = StratifiedKFold if stratified else KFold
        splitter = kind(n_splits, shuffle=shuffle, random_state=random_state if shuffle else None)
        folds = list(splitter.split(x, labels))
    scores = []
    with _small_problem_threads(x):
        for train, test in folds:
            model = _logistic(standardize, max_iter).fit(x[train], labels[train])
            scores.append([model.score(x[test], labels[test])])
    return Score("accuracy", np.array(scores))


@dataclass
class DecodingTable:
    """``scores[layer][target]`` for every decoded pair."""

    scores: dict[str, dict[str, Score]] = field(default_factory=dict)

    @property
    def layers(self) -> list[str]:
        return list(self.scores)

    @property
    def targets(self) -> list[str]:
        seen: list[str] = []
        for by_target in self.scores.values():
            seen.extend(t for t in by_target if t not in seen)
        return seen

    def rows(self) -> list[dict[str, Any]]:
        return [
            {"layer": layer, "target": target, "metric": s.metric, "mean": s.mean, "std": s.std}
            for layer, by_target in self.scores.items()
            for target, s in by_target.items()
        ]

    def to_dict(self) -> dict[str, Any]:
        return {layer: {t: s.to_dict() for t, s in bt.items()} for layer, bt in self.scores.items()}

    def write_csv(self, path: str | os.PathLike) -> Path:
        return write_csv(path, self.rows())

    def write_json(self, path: str | os.PathLike) -> Path:
        return write_json(path, self)


def decode_layers(
    ds: RolloutDataset,
    layers: Sequence[str] = DEFAULT_LAYERS,
    *,
    episode_targets: Sequence[str] = DEFAULT_EPISODE_TARGETS,
    step_targets: Mapping[str, Quantity] | None = None,
    class_target: str | None = "condition",
    episodes: EpisodeSelection = None,
    max_rows: int | None = None,
    seed: int = 0,
    n_splits: int = N_SPLITS,
    random_state: int | None = RANDOM_STATE,
    standardize: bool = False,
    shuffle: bool = True,
    group_by_episode: bool = False,
    clip_action: bool = True,
) -> DecodingTable:
    """Decode every target from every layer (absent layers/targets are skipped).

    Args:
        ds: the dataset (the paper used Baoding-LV, where the parameters vary widely).
        layers: per-step input fields.
        episode_targets: per-episode fields, broadcast to the episode's steps.
        step_targets: ``{label: Quantity}`` per-step targets (default joint position ``qpos`` and
            velocity ``qvel``).
        class_target: per-episode categorical field for logistic decoding (``None`` to skip).
        episodes: restrict to these episodes.
        max_rows: use a random subset of this many rows (same rows for every pair) to bound time.
        seed: for that subset.
        n_splits, random_state: the folds (regressions and the logistic decoder).
        standardize: standardise the logistic decoder's inputs (default: raw, as the reference).
        shuffle: the logistic decoder's stratified folds are shuffled (reference); ``False``
            keeps them in row order.
        group_by_episode: hold out whole episodes instead of shuffled steps (see module doc).
        clip_action: read the ``action`` layer clipped to ``[-1, 1]`` (reference).
    """
    idx = ds.episode_indices(episodes)
    n = int(ds.episode_lengths[idx].sum())
    rows = np.arange(n)
    if max_rows is not None and max_rows < n:
        rows = np.sort(np.random.default_rng(seed).choice(n, size=max_rows, replace=False))
    step_targets = DEFAULT_STEP_TARGETS if step_targets is None else step_targets
    targets: dict[str, np.ndarray] = {}
    for name in episode_targets:
        if name in ds.episode_fields:
            targets[name] = ds.broadcast(name, idx)[rows]
    for label, quantity in step_targets.items():
        if quantity_available(ds, quantity):
            targets[label] = read_quantity(ds, quantity, idx)[rows]
    labels = None
    if class_target is not None and class_target in ds.episode_fields:
        labels = ds.broadcast(class_target, idx)[rows]
    groups = ds.row_episode(idx)[rows] if group_by_episode else None
    # All continuous targets in one multi-output least-squares fit per fold: each output's fit is
    # independent, so this equals fitting them one by one, with one factorisation per fold.
    columns = [np.asarray(y, dtype=np.float64).reshape(len(rows), -1) for y in targets.values()]
    bounds = np.cumsum([0] + [c.shape[1] for c in columns])
    stacked = np.concatenate(columns, axis=1) if columns else None
    table = DecodingTable()
    for layer in layers:
        if layer not in ds.step_fields:
            continue
        x = read_layer(ds, layer, idx, clip=clip_action)[rows]
        table.scores[layer] = {}
        if stacked is not None:
            joint = linear_decoding(
                x, stacked, n_splits=n_splits, random_state=random_state, groups=groups
            )
            for i, name in enumerate(targets):
                fold = joint.fold_scores[:, bounds[i] : bounds[i + 1]]
                table.scores[layer][name] = Score("r2", fold)
        if labels is not None:
            table.scores[layer][class_target] = logistic_decoding(
                x,
                labels,
                n_splits=n_splits,
                shuffle=shuffle,
                standardize=standardize,
                groups=groups,
                random_state=random_state,
            )
    return table
