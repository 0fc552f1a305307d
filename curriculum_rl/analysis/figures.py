"""Figures in the spirit of the paper's Figures 3-6, one function per analysis.

Every function returns a :class:`matplotlib.figure.Figure` built without ``pyplot`` (no global
state, no GUI backend: saving renders through Agg whatever backend the process uses) and saves it
as PNG when ``path`` is given.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from curriculum_rl.analysis.csi import CSIResult
from curriculum_rl.analysis.decoding import DecodingTable
from curriculum_rl.analysis.direction import DirectionDecoding
from curriculum_rl.analysis.embedding import UMAPResult
from curriculum_rl.analysis.muscles import ActiveMuscles
from curriculum_rl.analysis.synergies import Dimensionality, PCAResult, SynergyTable
from curriculum_rl.analysis.tangling import TanglingResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

PathLike = str | os.PathLike | None


def _figure(ncols: int = 1, width: float = 4.0, height: float = 3.2) -> tuple[Figure, list[Axes]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * ncols, height), layout="constrained")
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, list(axes)


def save(fig: Figure, path: PathLike, *, dpi: int = 150) -> Figure:
    """Save ``fig`` as PNG at ``path`` (parents created) when a path is given; return it."""
    if path is not None:
        os.makedirs(os.path.dirname(os.fspath(path)) or ".", exist_ok=True)
        fig.savefig(path, dpi=dpi)
    return fig


def _cumulative(curve: PCAResult | Dimensionality | np.ndarray) -> np.ndarray:
    if isinstance(curve, PCAResult | Dimensionality):
        return curve.cumulative
    return np.cumsum(np.asarray(curve, dtype=np.float64))  # explained-variance ratios


def _draw_cumulative(
    ax: Axes,
    curves: Mapping[str, PCAResult | Dimensionality | np.ndarray],
    thresholds: Sequence[float],
    max_components: int | None,
) -> None:
    for label, curve in curves.items():
        cum = _cumulative(curve)[:max_components]
        ax.plot(np.arange(1, cum.size + 1), cum, marker="o", ms=3, label=label)
    for t in thresholds:
        ax.axhline(t, color="0.6", ls="--", lw=0.8)
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("number of PCs")
    ax.set_ylabel("cumulative explained variance")
    ax.set_ylim(0, 1.02)
    ax.legend(frameon=False, fontsize=8)


def plot_cumulative_variance(
    curves: Mapping[str, PCAResult | Dimensionality | np.ndarray],
    *,
    thresholds: Sequence[float] = (0.85, 0.95),
    max_components: int | None = None,
    title: str = "",
    path: PathLike = None,
) -> Figure:
    """Cumulative explained variance per curve (Figure 3A/B); arrays are EV ratios."""
    fig, (ax,) = _figure()
    _draw_cumulative(ax, curves, thresholds, max_components)
    ax.set_title(title)
    return save(fig, path)


def plot_synergy_table(
    table: SynergyTable, *, max_components: int | None = None, path: PathLike = None
) -> Figure:
    """One cumulative-variance panel per quantity, one curve per group, dims in the legend."""
    quantities = list(table.results)
    fig, axes = _figure(max(1, len(quantities)))
    for ax, q in zip(axes, quantities, strict=False):
        curves = {f"{g} ({d.mean:g})": d for g, d in table.results[q].items()}
        _draw_cumulative(ax, curves, table.thresholds, max_components)
        ax.set_title(q.replace("_", " "))
    return save(fig, path)


def plot_csi(
    results: Mapping[str, CSIResult] | Sequence[CSIResult],
    *,
    markers: Mapping[str, float] | None = None,
    title: str = "",
    path: PathLike = None,
) -> Figure:
    """Solved fraction (mean +- SEM band) vs number of kept PCs (Figure 4B, 5C/F).

    ``markers`` draws dashed vertical lines, e.g. ``{"95% EV, muscles": 15}``.
    """
    items = (
        results.items()
        if isinstance(results, Mapping)
        else ((r.label or r.order.replace("_", " "), r) for r in results)
    )
    fig, (ax,) = _figure(width=4.8)
    for label, r in items:
        order = np.argsort(r.n_kept)
        x, m, s = r.n_kept[order], r.mean[order], np.nan_to_num(r.sem[order])
        (line,) = ax.plot(x, m, marker="o", ms=3, label=label)
        ax.fill_between(x, m - s, m + s, color=line.get_color(), alpha=0.25, lw=0)
    for i, (label, x) in enumerate((markers or {}).items()):
        ax.axvline(x, color=f"C{i + 5}", ls="--", lw=1, label=label)
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("number of PCs kept")
    ax.set_ylabel("solved fraction")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.legend(frameon=False, fontsize=8)
    return save(fig, path)


def plot_active_muscles(
    curves: Mapping[str, ActiveMuscles] | Sequence[ActiveMuscles],
    *,
    title: str = "",
    path: PathLike = None,
) -> Figure:
    """Mean number of active muscles (+- std over steps) vs threshold (Figure 4C)."""
    items = curves.items() if isinstance(curves, Mapping) else ((c.label, c) for c in curves)
    fig, (ax,) = _figure()
    report = None
    for label, c in items:
        (line,) = ax.plot(
            c.thresholds * 100,
            c.mean_active,
            label=f"{label} ({c.at_report:.1f} at {c.report_threshold:.0%})",
        )
        ax.fill_between(
            c.thresholds * 100,
            c.mean_active - c.std_active,
            c.mean_active + c.std_active,
            color=line.get_color(),
            alpha=0.2,
            lw=0,
        )
        report = c.report_threshold
    if report is not None:
        ax.axvline(report * 100, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("activation threshold (%)")
    ax.set_ylabel("active muscles")
    ax.set_title(title)
    ax.legend(frameon=False, fontsize=8)
    return save(fig, path)


def plot_direction_decoding(
    result: DirectionDecoding, *, title: str = "", path: PathLike = None
) -> Figure:
    """Direction-decoding accuracy per group of pose PCs, +- std over folds (Figure 4D)."""
    fig, (ax,) = _figure()
    means = [s.mean for s in result.scores]
    stds = [s.std for s in result.scores]
    ax.bar(result.labels, means, yerr=stds, capsize=3, color="C0")
    ax.axhline(result.chance, color="0.5", ls="--", lw=0.8, label="chance")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("decoding accuracy")
    ax.set_title(title)
    ax.legend(frameon=False, fontsize=8)
    return save(fig, path)


def plot_tangling(
    results: Mapping[str, TanglingResult],
    *,
    pairs: Sequence[tuple[str, str]] = (("observation", "lstm_c"), ("action", "lstm_c")),
    title: str = "",
    path: PathLike = None,
) -> Figure:
    """Mean tangling per layer (+- SEM) and per-episode scatters of layer pairs (Figure 6B).

    Each pair ``(x, y)`` plots the per-episode Q of ``y`` against that of ``x`` with the identity
    line; points below it are episodes where ``y`` is less tangled. Pairs with a missing layer
    are skipped.
    """
    pairs = [(a, b) for a, b in pairs if a in results and b in results]
    fig, axes = _figure(1 + len(pairs))
    layers = list(results)
    axes[0].bar(
        layers,
        [results[k].mean for k in layers],
        yerr=[np.nan_to_num(results[k].sem) for k in layers],
        capsize=3,
        color="C1",
    )
    axes[0].set_yscale("log")
    axes[0].set_ylabel("tangling Q")
    axes[0].tick_params(axis="x", rotation=45)
    axes[0].set_title(title)
    for ax, (a, b) in zip(axes[1:], pairs, strict=True):
        qa, qb = results[a], results[b]
        common, ia, ib = np.intersect1d(qa.episodes, qb.episodes, return_indices=True)
        x, y = qa.per_episode[ia], qb.per_episode[ib]
        ax.scatter(x, y, s=6, alpha=0.6)
        positive = np.concatenate([x, y])
        positive = positive[positive > 0]
        if positive.size:
            lo, hi = positive.min() * 0.8, positive.max() * 1.25
            ax.plot([lo, hi], [lo, hi], color="0.4", lw=0.8, ls="--")
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel(f"Q {a}")
        ax.set_ylabel(f"Q {b}")
        ax.set_title(f"{int((y < x).sum())}/{common.size} episodes below", fontsize=9)
    return save(fig, path)


def plot_decoding(
    table: DecodingTable, *, kind: str = "bars", title: str = "", path: PathLike = None
) -> Figure:
    """Decoding score per target and layer (Figure 6C): grouped bars (+- std) or a heatmap."""
    layers, targets = table.layers, table.targets
    mean = np.full((len(layers), len(targets)), np.nan)
    std = np.full_like(mean, np.nan)
    for i, layer in enumerate(layers):
        for j, target in enumerate(targets):
            s = table.scores[layer].get(target)
            if s is not None:
                mean[i, j], std[i, j] = s.mean, s.std
    if kind == "heatmap":
        fig, (ax,) = _figure(
            width=max(4.0, 0.6 * len(targets) + 2), height=max(3.0, 0.4 * len(layers) + 1.5)
        )
        im = ax.imshow(np.clip(mean, 0, 1), vmin=0, vmax=1, cmap="viridis", aspect="auto")
        for (i, j), v in np.ndenumerate(mean):
            if np.isfinite(v):
                ax.text(
                    j,
                    i,
                    f"{v:.2f}",
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="w" if v < 0.6 else "k",
                )
        ax.set_xticks(range(len(targets)), targets, rotation=45, ha="right")
        ax.set_yticks(range(len(layers)), layers)
        fig.colorbar(im, ax=ax, label="R$^2$ / accuracy")
    elif kind == "bars":
        fig, (ax,) = _figure(width=max(5.0, 0.9 * len(targets) + 2))
        width = 0.8 / max(1, len(layers))
        xs = np.arange(len(targets))
        for i, layer in enumerate(layers):
            ax.bar(
                xs + (i - (len(layers) - 1) / 2) * width,
                np.clip(mean[i], 0, None),
                width,
                yerr=np.nan_to_num(std[i]),
                capsize=1.5,
                label=layer,
            )
        ax.set_xticks(xs, targets, rotation=45, ha="right")
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("R$^2$ / accuracy")  # negative R^2 drawn as 0
        ax.legend(frameon=False, fontsize=7, ncols=2)
    else:
        raise ValueError(f"kind must be 'bars' or 'heatmap', not {kind!r}")
    ax.set_title(title)
    return save(fig, path)


def plot_umap(
    result: UMAPResult, *, title: str = "", path: PathLike = None, dpi: int = 80
) -> Figure:
    """3D UMAP embedding per layer (Figure 6A): top row coloured by condition, bottom row by
    phase (a cyclic map for target angles). The silhouette of the conditions is in each title."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    layers = list(result.layers)
    n = max(1, len(layers))
    fig = Figure(figsize=(2.9 * n, 6.0), layout="constrained")
    names = sorted(set(result.condition.tolist()))
    colour_of = {c: f"C{i % 10}" for i, c in enumerate(names)}
    cmap = "hsv" if result.cyclic_phase else "viridis"
    phase_art = None
    for j, layer in enumerate(layers):
        emb = result.layers[layer]
        x, y, z = emb.embedding.T
        top = fig.add_subplot(2, n, j + 1, projection="3d")
        for c in names:
            sel = result.condition == c
            top.scatter(x[sel], y[sel], z[sel], s=0.5, alpha=0.6, color=colour_of[c], label=c)
        sil = "" if np.isnan(emb.silhouette) else f"\nsilhouette {emb.silhouette:.2f}"
        top.set_title(f"{layer}{sil}", fontsize=9)
        bottom = fig.add_subplot(2, n, n + j + 1, projection="3d")
        phase_art = bottom.scatter(x, y, z, s=0.5, alpha=0.6, c=result.phase, cmap=cmap)
        for ax in (top, bottom):
            ax.set_xticklabels([])
            ax.set_yticklabels([])
            ax.set_zticklabels([])
    if names and names != [""]:
        handles = [Line2D([], [], ls="", marker="o", color=colour_of[c], label=c) for c in names]
        fig.legend(handles=handles, loc="outside upper right", frameon=False, fontsize=8)
    if phase_art is not None:
        fig.colorbar(phase_art, ax=fig.axes[-1], label=result.phase_label, shrink=0.6)
    fig.suptitle(title or f"UMAP of {result.episodes.size} steps", fontsize=10)
    return save(fig, path, dpi=dpi)
