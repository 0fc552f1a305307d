"""CSI in the simulator: run a checkpoint's policy with its actions confined to a PC subspace.

:func:`simulate_csi` evaluates the policy with ``env.step(project(policy_action))`` (the
evaluation loop's ``action_transform``) at every point of a sweep, for each order, and reports
the task's primary metric (Baoding: solved fraction) as mean ± SEM over the episodes of each
point. The PCs come from :func:`~curriculum_rl.analysis.csi.action_pca` of a dataset of the same
task or of another one (cross-task CSI); their dimension must be the env's action size.

Every point runs the same episodes: each variant ``j`` of ``on`` is re-seeded with ``seed + j``,
so points differ only by the projection (common random numbers), and removing nothing gives
exactly the policy's own evaluation with that seed. Points with the same kept set (``k = 0``
and ``k = M`` in both orders) are evaluated once.

Clipping follows the reference (see :mod:`curriculum_rl.analysis.csi`): PCs of the clipped
actions, the clipped action projected, the projection sent unclipped. Each point also counts the
fraction of action entries it sent outside ``[-1, 1]`` (``CSIResult.beyond_bounds``); the env
clips those (our hand envs map ``clip(a)`` through the sigmoid) where MyoSuite would have applied
the sigmoid to ``a`` itself, so it says how much of the control signal can differ from the
reference's protocol.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis import figures
from curriculum_rl.analysis.csi import (
    ORDERS,
    ActionInput,
    CSIResult,
    Send,
    SubspaceProjector,
    action_pca,
    csi_sweep,
)
from curriculum_rl.analysis.reader import RolloutDataset
from curriculum_rl.analysis.recorder import checkpoint_context
from curriculum_rl.analysis.report_sections import (
    AnalysisError,
    Section,
    output_files,
    require_field,
)
from curriculum_rl.analysis.results import write_csv, write_json
from curriculum_rl.analysis.synergies import PCAResult, dimensionality


def _variants(on: str | Sequence[str]) -> list[str]:
    names = on.split(",") if isinstance(on, str) else list(on)
    names = [str(v).strip() for v in names if str(v).strip()]
    if not names:
        raise ValueError("CSI needs at least one variant to evaluate on")
    return names


class ProjectedEvaluation:
    """``evaluate(project) -> per-episode metric values``, on one env reused for every point.

    Args:
        ctx: a loaded ``CheckpointContext``.
        on: variants to evaluate on (each runs ``episodes`` episodes, seed ``seed + j``).
        episodes: episodes per variant and point (exactly).
        num_envs: envs in lockstep.
        seed: base env seed.
        metric: the per-episode statistic to return (default: the task's primary metric).
    """

    def __init__(
        self,
        ctx: Any,
        on: str | Sequence[str],
        *,
        episodes: int,
        num_envs: int = 16,
        seed: int = 0,
        metric: str | None = None,
    ) -> None:
        self.ctx = ctx
        self.variants = [ctx.variant(v) for v in _variants(on)]
        self.episodes = int(episodes)
        self.num_envs = int(num_envs)
        self.seed = int(seed)
        self.metric = metric or ctx.plugin.primary_metric
        self._env: Any = None
        self._cache: dict[tuple, tuple[np.ndarray, float]] = {}
        self.beyond_bounds: list[float] = []
        """Per call, the fraction of action entries sent outside ``[-1, 1]``."""

    @property
    def env(self) -> Any:
        if self._env is None:
            self._env = self.ctx.make_env(self.num_envs, self.variants[0][1], self.seed)
        return self._env

    @property
    def action_size(self) -> int:
        return int(self.env.action_size)

    def stats(
        self, project: Callable[[np.ndarray], np.ndarray] | None, counts: list[int] | None = None
    ) -> dict[str, np.ndarray]:
        """All per-episode statistics of one point, variants concatenated in order.

        ``counts``, if given, accumulates ``[entries sent outside [-1, 1], entries sent]``.
        """
        from curriculum_rl.train.evaluation import run_episodes

        transform = project
        if project is not None and counts is not None:

            def transform(action: np.ndarray) -> np.ndarray:
                out = project(action)
                counts[0] += int((np.abs(out) > 1.0).sum())
                counts[1] += int(out.size)
                return out

        parts = []
        for j, (_, params) in enumerate(self.variants):
            self.env.set_params(params)
            parts.append(
                run_episodes(
                    self.env,
                    self.ctx.actor,
                    self.episodes,
                    self.seed + j,
                    action_transform=transform,
                    exact=True,
                )
            )
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def __call__(self, project: Callable[[np.ndarray], np.ndarray] | None) -> np.ndarray:
        key = None
        if isinstance(project, SubspaceProjector):
            kept = tuple(int(i) for i in np.sort(project.kept))
            key = (kept, project.keep_mean, project.clip_input, project.clip_output)
        if key is None or key not in self._cache:
            counts = [0, 0]
            values = self.stats(project, counts)[self.metric]
            result = (values, counts[0] / counts[1] if counts[1] else float("nan"))
            if key is None:
                self.beyond_bounds.append(result[1])
                return values
            self._cache[key] = result
        values, beyond = self._cache[key]
        self.beyond_bounds.append(beyond)
        return values

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None


def simulate_csi(
    checkpoint: str | os.PathLike | Any,
    pca: PCAResult,
    *,
    on: str | Sequence[str],
    episodes: int = 50,
    num_envs: int = 16,
    seed: int = 0,
    orders: Sequence[str] = ORDERS,
    k_removed: Sequence[int] | None = None,
    keep_mean: bool = True,
    actions: ActionInput = "clipped",
    send: Send = "unclipped",
    metric: str | None = None,
    label: str = "",
    on_point: Callable[[str, int, float, float], None] | None = None,
) -> dict[str, CSIResult]:
    """CSI sweeps of a checkpoint's policy in its simulator, one :class:`CSIResult` per order.

    Args:
        checkpoint: checkpoint file, run directory or ``CheckpointContext``.
        pca: the action basis (e.g. ``action_pca(RolloutDataset(...))``, of this or another task).
        on: variant(s) to evaluate on (``"SV_cw,SV_ccw"`` or a list).
        episodes: episodes per variant per point.
        num_envs: envs in lockstep.
        seed: env seed (variant ``j`` uses ``seed + j``).
        orders: ``best_to_worst`` and/or ``worst_to_best``.
        k_removed: the sweep's points (default ``0..M``).
        keep_mean: project around the PCA mean (reference) or the origin (Equation 2).
        actions: project the clipped action (``"clipped"``, reference; fit ``pca`` on clipped
            actions too, as :func:`action_pca` does by default) or the raw mean (``"raw"``).
        send: the projection goes to the env ``"unclipped"`` (reference) or ``"clipped"``.
        metric: per-episode statistic (default: the task's primary metric).
        label: stored on the results.
        on_point: progress callback ``(order, k, mean, sem)``.
    """
    ctx = checkpoint_context(checkpoint)
    evaluation = ProjectedEvaluation(
        ctx, on, episodes=episodes, num_envs=num_envs, seed=seed, metric=metric
    )
    try:
        dims = pca.components.shape[1]
        if dims != evaluation.action_size:
            raise ValueError(
                f"the PCs have dimension {dims} but task {ctx.task!r} has {evaluation.action_size} "
                "actions: CSI needs PCs of actions of the same size"
            )
        results = {}
        for order in orders:
            report = None if on_point is None else (lambda k, m, s, o=order: on_point(o, k, m, s))
            start = len(evaluation.beyond_bounds)
            results[order] = csi_sweep(
                pca,
                evaluation,
                order=order,
                k_removed=k_removed,
                keep_mean=keep_mean,
                actions=actions,
                send=send,
                label=label or order.replace("_", " "),
                on_point=report,
            )
            results[order].beyond_bounds = np.array(evaluation.beyond_bounds[start:])
        return results
    finally:
        evaluation.close()


def run_csi(
    checkpoint: Any,
    pcs: RolloutDataset | Sequence[RolloutDataset],
    out: str | os.PathLike,
    *,
    on: str | Sequence[str] | None = None,
    episodes: int = 20,
    num_envs: int = 16,
    seed: int = 0,
    orders: Sequence[str] | None = None,
    k_removed: Sequence[int] | None = None,
    keep_mean: bool = True,
    actions: ActionInput = "clipped",
    send: Send = "unclipped",
    progress: Any = None,
) -> Section:
    """Figure 4B: the policy's solved fraction with actions confined to kept action PCs.

    ``on`` defaults to the variants the (first same-task) PC dataset was recorded on. Writes
    ``csi.csv`` (one row per order and point), ``csi.json`` and ``csi.png`` into ``out``.
    """
    out = Path(out)
    sources = [pcs] if isinstance(pcs, RolloutDataset) else list(pcs)
    for ds in sources:
        require_field(ds, "action")
    ctx = checkpoint_context(checkpoint)
    if on is None:
        same = [ds for ds in sources if ds.attrs.get("task") == ctx.task]
        parts = same[0].attrs.get("parts") if same else None
        if not parts:
            raise AnalysisError(
                "say which variants to evaluate CSI on (--on): the PC datasets are not "
                f"recordings of task {ctx.task!r} (variants: {', '.join(ctx.plugin.variants)})"
            )
        on = [p["variant"] for p in parts]
    names = _variants(on)
    pca = action_pca(sources[0] if len(sources) == 1 else sources, actions=actions)
    label = ",".join(Path(ds.path).stem for ds in sources)
    results = simulate_csi(
        ctx,
        pca,
        on=names,
        episodes=episodes,
        num_envs=num_envs,
        seed=seed,
        orders=list(orders or ORDERS),
        k_removed=k_removed,
        keep_mean=keep_mean,
        actions=actions,
        send=send,
        on_point=progress,
    )
    dims = dimensionality(pca)
    markers = {f">{t:.0%} EV": n for t, n in zip(dims.thresholds, dims.counts, strict=True)}
    csv, js, png = output_files(out, "csi", ".csv", ".json", ".png")
    write_csv(csv, [row for r in results.values() for row in r.rows()])
    meta = {
        "pcs": label,
        "on": names,
        "episodes_per_variant": episodes,
        "actions": actions,
        "send": send,
    }
    write_json(js, {**meta, "results": results})
    metric = ctx.plugin.primary_metric
    figures.plot_csi(results, markers=markers, title=f"CSI on {','.join(names)}", path=png)
    numbers: dict[str, Any] = {
        "metric": metric,
        "pcs": label,
        "on": names,
        "episodes_per_point": episodes * len(names),
        "actions": actions,
        "send": send,
        "ev_markers": markers,
        "orders": {
            order: [
                {"n_kept": int(n), "mean": float(m), "sem": float(s), "beyond_bounds": float(b)}
                for n, m, s, b in zip(r.n_kept, r.mean, r.sem, r.beyond_bounds, strict=True)
            ]
            for order, r in results.items()
        },
    }
    lines = [
        f"CSI ({metric}, {numbers['episodes_per_point']} episodes per point; PCs of {label}, "
        f"{actions} actions, sent {send}):"
    ]
    for order, r in results.items():
        pts = "  ".join(
            f"{int(n)}:{m:.3f}±{np.nan_to_num(s):.3f}"
            for n, m, s in sorted(zip(r.n_kept, r.mean, r.sem, strict=True))
        )
        lines.append(f"  {order:<14} (kept PCs: mean±SEM) {pts}")
    beyond = np.concatenate([r.beyond_bounds for r in results.values()])
    if beyond.size and np.isfinite(beyond).any():
        lines.append(
            f"  action entries sent outside [-1, 1]: up to {np.nanmax(beyond):.1%} per point "
            "(the env clips them)"
        )
    return Section("csi", numbers, [csv, js, png], lines)
