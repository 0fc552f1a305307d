"""Control subspace inactivation (CSI): confine the policy's actions to a subspace of action PCs.

The principal directions come from a PCA of a dataset's *actions* — the pre-mapping policy outputs
(``action``, before the muscle mapping), as the reference did — of the same task or of another
task (cross-task CSI, Figure 5): pass any :class:`~curriculum_rl.analysis.synergies.PCAResult`,
e.g. :func:`action_pca` of another recording, or of several pooled together.

Projection. With ``C`` the kept components (rows) and ``mu`` the PCA mean, the reference computed
``a' = ((a - mu) C^T) C + mu``: it projects the deviation from the mean action and adds the mean
back (``keep_mean=True``, our default). The paper's Equation 2, ``a~ = sum_{i not in S} <a, w_i>
w_i``, projects the raw action through the origin (``keep_mean=False``). Both give the policy's
own action when nothing is removed and a constant action (``mu``, or 0) when everything is; in
between they differ by the mean's component along the removed directions. Keeping every component
of a full basis returns the (clipped) input unchanged (bit for bit; no round-off from the two
products).

Orderings, for ``k`` components removed out of ``M``:
``best_to_worst`` keeps ``components[:M-k]`` (drops low-variance PCs first; Figure 4B blue, read as
"PCs added in decreasing order of variance"), ``worst_to_best`` keeps ``components[k:]`` (drops the
high-variance PCs first; red). The default sweep is ``k = 0..M``, i.e. it includes the all-removed
point the paper plots at the left (the reference looped ``k = 0..M-1``).

Clipping, as the reference (Figure S4): its datasets' actions were sb3's ``predict`` output, the
policy's mean clipped to ``[-1, 1]``, so its PCA was fitted on clipped actions, the projector was
applied to the clipped action, and the projected action ``a'`` went to MyoSuite unclipped (which
applies the sigmoid muscle mapping to any real ``a'``). Our defaults follow it:
``actions="clipped"`` (PCA and projector input clipped) and ``send="unclipped"`` (the projector
does not clip its output). ``actions="raw"`` fits and projects the unclipped mean and
``send="clipped"`` clips ``a'`` before the env -- together, the behaviour before. Every env of this
project clips its input to ``[-1, 1]`` (the Baoding hand maps ``clip(a)`` through the sigmoid), so
there ``a'`` outside ``[-1, 1]`` still acts clipped: the simulator reports, per point, the
fraction of action entries sent outside ``[-1, 1]`` (``beyond_bounds``), the entries on which
MyoSuite's excitation would have differed.

Simulator side: the sweep calls ``evaluate(project)`` once per point; ``evaluate`` runs episodes
with ``env.step(project(policy_action))`` and returns their per-episode solved fractions. SEM is
``std(ddof=1) / sqrt(n)`` (NaN for fewer than two episodes).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from curriculum_rl.analysis.dataset import EpisodeSelection, RolloutDataset, write_csv, write_json
from curriculum_rl.analysis.signals import clip_action
from curriculum_rl.analysis.synergies import PCAResult, fit_pca

Order = Literal["best_to_worst", "worst_to_best"]
ORDERS: tuple[str, ...] = ("best_to_worst", "worst_to_best")
ActionInput = Literal["clipped", "raw"]
ACTION_INPUTS: tuple[str, ...] = ("clipped", "raw")
Send = Literal["unclipped", "clipped"]
SENDS: tuple[str, ...] = ("unclipped", "clipped")
Evaluate = Callable[[Callable[[np.ndarray], np.ndarray]], np.ndarray]
"""``evaluate(project) -> per-episode solved fractions`` for one CSI point."""


def _check(value: str, allowed: tuple[str, ...], what: str) -> None:
    if value not in allowed:
        raise ValueError(f"unknown {what} {value!r}; use one of {allowed}")


def action_pca(
    datasets: RolloutDataset | Sequence[RolloutDataset],
    field_name: str = "action",
    *,
    episodes: EpisodeSelection = None,
    actions: ActionInput = "clipped",
) -> PCAResult:
    """Full PCA of the actions of one dataset, or of several datasets' rows pooled together.

    ``actions="clipped"`` (reference) fits on the actions clipped to ``[-1, 1]``, ``"raw"`` on
    the recorded mean. ``episodes`` applies to a single dataset only.
    """
    _check(actions, ACTION_INPUTS, "actions")

    def rows(ds: RolloutDataset, sel: EpisodeSelection = None) -> np.ndarray:
        x = ds.field(field_name, sel)
        return clip_action(x) if actions == "clipped" else x

    if isinstance(datasets, RolloutDataset):
        return fit_pca(rows(datasets, episodes))
    if episodes is not None:
        raise ValueError("episodes= selects within a single dataset")
    return fit_pca(np.concatenate([rows(ds) for ds in datasets]))


def kept_components(
    n_components: int, k_removed: int, order: Order = "best_to_worst"
) -> np.ndarray:
    """Indices of the components kept when ``k_removed`` are inactivated in ``order``."""
    if not 0 <= k_removed <= n_components:
        raise ValueError(f"k_removed={k_removed} outside 0..{n_components}")
    if order == "best_to_worst":
        return np.arange(n_components - k_removed)
    if order == "worst_to_best":
        return np.arange(k_removed, n_components)
    raise ValueError(f"unknown order {order!r}; use one of {ORDERS}")


@dataclass(frozen=True)
class SubspaceProjector:
    """``a -> ((a - mu) C^T) C + mu`` (or ``(a C^T) C`` without the mean), on ``[..., M]`` arrays.

    Attributes:
        mean: ``[M]`` the PCA mean ``mu``.
        basis: ``[n_kept, M]`` orthonormal kept components ``C``.
        kept: their indices in the PCA.
        keep_mean: project around the mean (reference) rather than the origin (Equation 2).
        identity: the basis spans the whole action space, so the map is the identity.
        clip_input: clip ``a`` to ``[-1, 1]`` before projecting (reference: ``actions="clipped"``).
        clip_output: clip the projected action to ``[-1, 1]`` (``send="clipped"``).
    """

    mean: np.ndarray
    basis: np.ndarray
    kept: np.ndarray
    keep_mean: bool = True
    identity: bool = False
    clip_input: bool = True
    clip_output: bool = False

    @property
    def projection_matrix(self) -> np.ndarray:
        """``P = C^T C`` (``[M, M]``), so ``a' = (a - mu) P + mu`` in any array library."""
        return self.basis.T @ self.basis

    @property
    def offset(self) -> np.ndarray:
        """The constant part ``mu - mu P`` of the affine map ``a' = a P + offset``."""
        if not self.keep_mean:
            return np.zeros_like(self.mean)
        return self.mean - self.mean @ self.projection_matrix

    def __call__(self, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action)
        if self.clip_input:
            a = clip_action(a)
        if self.identity:
            return clip_action(a) if self.clip_output else a.copy()
        out_dtype = a.dtype if a.dtype.kind == "f" else np.float64
        x = a.astype(np.float64)
        if self.keep_mean:
            out = ((x - self.mean) @ self.basis.T) @ self.basis + self.mean
        else:
            out = (x @ self.basis.T) @ self.basis
        if self.clip_output:
            out = clip_action(out)
        return out.astype(out_dtype)


def projector(
    pca: PCAResult,
    kept: Sequence[int] | np.ndarray,
    *,
    keep_mean: bool = True,
    actions: ActionInput = "clipped",
    send: Send = "unclipped",
) -> SubspaceProjector:
    """A projector onto the span of the given components of ``pca`` (clipping: module doc)."""
    _check(actions, ACTION_INPUTS, "actions")
    _check(send, SENDS, "send")
    kept = np.asarray(kept, dtype=np.int64).reshape(-1)
    dims = pca.components.shape[1]
    full = len(np.unique(kept)) == dims
    return SubspaceProjector(
        pca.mean.copy(),
        pca.components[kept].copy(),
        kept,
        keep_mean,
        full,
        clip_input=actions == "clipped",
        clip_output=send == "clipped",
    )


def make_projector(
    pca: PCAResult,
    k_removed: int,
    order: Order = "best_to_worst",
    *,
    keep_mean: bool = True,
    actions: ActionInput = "clipped",
    send: Send = "unclipped",
) -> SubspaceProjector:
    """The projector of one sweep point: ``k_removed`` components inactivated in ``order``."""
    kept = kept_components(pca.n_components, k_removed, order)
    return projector(pca, kept, keep_mean=keep_mean, actions=actions, send=send)


def sem(values: np.ndarray) -> float:
    """Standard error of the mean, ``std(ddof=1) / sqrt(n)``; NaN below two values."""
    values = np.asarray(values, dtype=np.float64).reshape(-1)
    if values.size < 2:
        return float("nan")
    return float(values.std(ddof=1) / np.sqrt(values.size))


@dataclass
class CSIResult:
    """One CSI curve.

    Attributes:
        order: ``best_to_worst`` or ``worst_to_best``.
        n_components: ``M``, the size of the basis.
        k_removed, n_kept: per point, components inactivated and kept (``n_kept = M - k``).
        mean, sem: solved fraction per point, over its episodes.
        values: the per-episode solved fractions of each point.
        keep_mean: the projection mode.
        label: free text naming the PC source (e.g. ``"baoding"``, ``"hand_pose"``).
        actions, send: the clipping of the projector's input and output (module doc).
        beyond_bounds: per point, the fraction of action entries sent outside ``[-1, 1]``
            (filled by the simulator; empty when unknown).
    """

    order: str
    n_components: int
    k_removed: np.ndarray
    n_kept: np.ndarray
    mean: np.ndarray
    sem: np.ndarray
    values: list[np.ndarray] = field(default_factory=list)
    keep_mean: bool = True
    label: str = ""
    actions: str = "clipped"
    send: str = "unclipped"
    beyond_bounds: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def rows(self) -> list[dict[str, Any]]:
        beyond = list(self.beyond_bounds) or [float("nan")] * len(self.k_removed)
        return [
            {
                "label": self.label,
                "order": self.order,
                "k_removed": int(k),
                "n_kept": int(n),
                "mean": float(m),
                "sem": float(s),
                "n_episodes": len(v),
                "beyond_bounds": float(b),
            }
            for k, n, m, s, v, b in zip(
                self.k_removed, self.n_kept, self.mean, self.sem, self.values, beyond, strict=True
            )
        ]

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "order": self.order,
            "n_components": self.n_components,
            "keep_mean": self.keep_mean,
            "actions": self.actions,
            "send": self.send,
            "k_removed": self.k_removed,
            "n_kept": self.n_kept,
            "mean": self.mean,
            "sem": self.sem,
            "values": self.values,
            "beyond_bounds": self.beyond_bounds,
        }

    def write_csv(self, path: str | os.PathLike) -> Path:
        return write_csv(path, self.rows())

    def write_json(self, path: str | os.PathLike) -> Path:
        return write_json(path, self)


def csi_sweep(
    pca: PCAResult,
    evaluate: Evaluate,
    *,
    order: Order = "best_to_worst",
    k_removed: Sequence[int] | None = None,
    keep_mean: bool = True,
    actions: ActionInput = "clipped",
    send: Send = "unclipped",
    label: str = "",
    on_point: Callable[[int, float, float], None] | None = None,
) -> CSIResult:
    """Run ``evaluate`` at every point of a CSI sweep.

    Args:
        pca: the basis (e.g. :func:`action_pca` of this or another task's dataset).
        evaluate: ``evaluate(project) -> per-episode solved fractions``.
        order: which components go first.
        k_removed: points to evaluate (default ``0..M``).
        keep_mean, actions, send: see the module docstring.
        label: stored on the result.
        on_point: called as ``on_point(k, mean, sem)`` after each point (progress, logging).
    """
    m = pca.n_components
    ks = np.arange(m + 1) if k_removed is None else np.asarray(k_removed, dtype=np.int64)
    means, sems, values = [], [], []
    for k in ks:
        clipping = {"keep_mean": keep_mean, "actions": actions, "send": send}
        v = np.asarray(evaluate(make_projector(pca, int(k), order, **clipping)), float)
        values.append(v.reshape(-1))
        means.append(float(v.mean()) if v.size else float("nan"))
        sems.append(sem(v))
        if on_point is not None:
            on_point(int(k), means[-1], sems[-1])
    means_, sems_ = np.array(means), np.array(sems)
    return CSIResult(order, m, ks, m - ks, means_, sems_, values, keep_mean, label, actions, send)
