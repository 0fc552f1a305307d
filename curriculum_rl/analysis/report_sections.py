"""The sections of the analysis report: one function per analysis that reads a dataset, writes
its numbers (JSON, CSV) and figure (PNG) into a directory, and returns a :class:`Section`
(headline numbers, files, summary lines).

CSI, which needs the simulator, has its own (:func:`curriculum_rl.analysis.csi_runner.run_csi`).
The command line (:mod:`curriculum_rl.analysis.cli`) and the report
(:mod:`curriculum_rl.analysis.report`) are thin layers over these. Defaults adapt to the
dataset: absent fields are skipped (and named in ``Section.numbers["missing"]``) unless the
analysis needs them, in which case :class:`AnalysisError` says which field is missing and why.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis import figures
from curriculum_rl.analysis.reader import RolloutDataset
from curriculum_rl.analysis.results import write_csv, write_json
from curriculum_rl.analysis.signals import (
    DEFAULT_MUSCLE_SIGNAL,
    MUSCLE_SIGNALS,
    clipped_action,
    has_muscles,
    muscle_field,
)

SYNERGY_QUANTITIES = {
    "position": "qpos",
    "velocity": "qvel",
    "muscle_activation": "ctrl",
    "action": "action",
}
DEFAULT_MAX_ROWS = 20_000


class AnalysisError(ValueError):
    """An analysis cannot run on this input (the message names the missing piece)."""


@dataclass
class Section:
    """What one analysis produced.

    Attributes:
        name: ``synergies``, ``csi``, ``muscles``, ``tangling``, ``decoding`` or ``direction``.
        numbers: headline numbers (JSON-serialisable).
        files: the files written.
        lines: a short human-readable summary.
        skipped: why the analysis did not run (then ``numbers`` and ``files`` are empty).
    """

    name: str
    numbers: dict[str, Any] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    lines: list[str] = field(default_factory=list)
    skipped: str | None = None
    seconds: float | None = None

    def to_dict(self, relative_to: Path | None = None) -> dict[str, Any]:
        files = [str(p.relative_to(relative_to) if relative_to else p) for p in self.files]
        return {
            "numbers": self.numbers,
            "files": files,
            "skipped": self.skipped,
            "seconds": self.seconds,
        }


def missing_field_message(ds: RolloutDataset, name: str) -> str:
    """``dataset X has no <name>: <why>``, using what the recorder noted about the env."""
    attrs = ds.attrs
    if attrs.get("recordable") is False:
        why = "the task's env does not implement step_record"
    elif "step_record_fields" in attrs:
        have = ", ".join(attrs["step_record_fields"]) or "nothing"
        why = f"the task's env's step_record does not provide it (it records: {have})"
    else:
        why = f"its per-step fields are: {', '.join(ds.step_fields)}"
    return f"dataset {ds.path} has no {name}: {why}"


def require_field(ds: RolloutDataset, name: str) -> None:
    """Raise :class:`AnalysisError` unless ``name`` is a per-step field of ``ds``."""
    if name not in ds.step_fields:
        raise AnalysisError(missing_field_message(ds, name))


def open_dataset(path: str | os.PathLike) -> RolloutDataset:
    """Open a dataset, with clear errors for a missing or foreign file."""
    path = Path(path)
    if not path.is_file():
        raise AnalysisError(f"dataset {path} does not exist")
    ds = RolloutDataset(path)
    try:
        _ = ds.n_episodes
    except (OSError, ValueError) as exc:
        raise AnalysisError(f"{path} is not a readable rollout dataset ({exc})") from exc
    if ds.n_episodes == 0:
        raise AnalysisError(f"dataset {path} holds no complete episode")
    return ds


def class_field(ds: RolloutDataset, requested: str | None = None) -> str | None:
    """The categorical per-episode field to group or decode by: ``requested``, else
    ``condition``, else ``variant`` -- whichever exists with two or more values."""
    if requested is not None:
        if requested not in ds.episode_fields:
            raise AnalysisError(
                f"dataset {ds.path} has no episode field {requested!r}; "
                f"it has: {', '.join(ds.episode_fields)}"
            )
        return requested
    for name in ("condition", "variant"):
        if name in ds.episode_fields and np.unique(ds.episode_field(name)).size > 1:
            return name
    return None


def control_frequency(ds: RolloutDataset, default: float = 40.0) -> float:
    """``1 / control_dt`` from the dataset's metadata (Baoding: 40 Hz), else ``default``."""
    dt = ds.attrs.get("control_dt")
    return 1.0 / float(dt) if dt else default


def output_files(out: Path, stem: str, *suffixes: str) -> list[Path]:
    return [out / f"{stem}{s}" for s in suffixes]


def run_synergies(
    ds: RolloutDataset,
    out: str | os.PathLike,
    *,
    quantities: Mapping[str, Any] | None = None,
    condition_field: str | None = None,
    max_components: int | None = 30,
    muscle_signal: str = DEFAULT_MUSCLE_SIGNAL,
) -> Section:
    """Table 3: PCs for >85% / >95% explained variance of positions, velocities, muscle
    activations (and the policy's actions, clipped to [-1, 1]), per condition and overall.

    ``muscle_signal``: ``"excitation"`` (``ctrl``, the reference's ``muscle_act``) or
    ``"activation"`` (``muscle_act``, MuJoCo's activation state), for the default quantities.
    """
    from curriculum_rl.analysis.synergies import quantity_available, synergy_table

    out = Path(out)
    if quantities is None:
        muscles = muscle_field(muscle_signal) if has_muscles(ds) else MUSCLE_SIGNALS["activation"]
        quantities = {**SYNERGY_QUANTITIES, "muscle_activation": muscles}
        if "action" in ds.step_fields:
            quantities["action"] = clipped_action
    quantities = dict(quantities)
    missing = [q for q, src in quantities.items() if not quantity_available(ds, src)]
    if not any(quantity_available(ds, quantities[q]) for q in quantities if q != "action"):
        names = [str(quantities[q]) for q in quantities if q != "action"]
        wanted = ", ".join(names[:-1]) + " or " * (len(names) > 1) + names[-1]
        raise AnalysisError(missing_field_message(ds, wanted))
    group = class_field(ds, condition_field)
    table = synergy_table(ds, quantities, condition_field=group)
    csv, js, png = output_files(out, "synergies", ".csv", ".json", ".png")
    table.write_csv(csv)
    write_json(js, table)
    figures.plot_synergy_table(table, max_components=max_components, path=png)
    numbers: dict[str, Any] = {
        q: {g: {"counts": list(d.counts), "mean": d.mean} for g, d in groups.items()}
        for q, groups in table.results.items()
    }
    numbers["thresholds"] = list(table.thresholds)
    numbers["group_by"] = group
    numbers["missing"] = missing
    lines = [f"synergies (PCs for >{', >'.join(f'{t:.0%}' for t in table.thresholds)} EV; mean):"]
    for q, groups in table.results.items():
        text = "  ".join(
            f"{g} {'/'.join(map(str, d.counts))} ({d.mean:g})" for g, d in groups.items()
        )
        lines.append(f"  {q:<18} {text}")
    if missing:
        lines.append(f"  not in the dataset: {', '.join(quantities[q] for q in missing)}")
    return Section("synergies", numbers, [csv, js, png], lines)


def run_muscles(
    ds: RolloutDataset,
    out: str | os.PathLike,
    *,
    field_name: str = DEFAULT_MUSCLE_SIGNAL,
    report_threshold: float = 0.05,
    condition_field: str | None = None,
) -> Section:
    """Figure 4C: mean number of active muscles vs the activation threshold.

    ``field_name``: a field, or a muscle signal (``"excitation"`` = ``ctrl``, the reference's;
    ``"activation"`` = ``muscle_act``).
    """
    from curriculum_rl.analysis.muscles import active_muscles

    out = Path(out)
    if field_name in MUSCLE_SIGNALS and not has_muscles(ds):
        raise AnalysisError(missing_field_message(ds, MUSCLE_SIGNALS["activation"]))
    field_name = muscle_field(field_name)
    require_field(ds, field_name)
    task = str(ds.attrs.get("task", "")) or "all"
    curves = {task: active_muscles(ds, field_name, report_threshold=report_threshold, label=task)}
    group = class_field(ds, condition_field)
    if group is not None:
        for value, idx in ds.groups(group).items():
            curves[value] = active_muscles(
                ds, field_name, episodes=idx, report_threshold=report_threshold, label=value
            )
    csv, js, png = output_files(out, "muscles", ".csv", ".json", ".png")
    write_csv(csv, [row for c in curves.values() for row in c.rows()])
    write_json(js, curves)
    figures.plot_active_muscles(curves, title=f"active muscles ({field_name})", path=png)
    main = curves[task]
    numbers = {
        "field": field_name,
        "n_muscles": main.n_muscles,
        "report_threshold": main.report_threshold,
        "active_at_threshold": {k: c.at_report for k, c in curves.items()},
    }
    lines = [
        f"active muscles ({field_name}, > {main.report_threshold:.0%}): "
        + ", ".join(f"{k} {c.at_report:.2f}" for k, c in curves.items())
        + f" of {main.n_muscles}"
    ]
    return Section("muscles", numbers, [csv, js, png], lines)


def run_tangling(
    ds: RolloutDataset,
    out: str | os.PathLike,
    *,
    layers: Sequence[str] | None = None,
    frequency: float | None = None,
    n_components: int = 8,
) -> Section:
    """Figure 6A-B: tangling Q of each layer's first PCs (mean over episodes, SEM)."""
    from curriculum_rl.analysis.tangling import DEFAULT_LAYERS, tangling_by_layer, write_tangling

    out = Path(out)
    wanted = list(DEFAULT_LAYERS if layers is None else layers)
    for name in wanted if layers is not None else []:
        require_field(ds, name)
    hz = control_frequency(ds) if frequency is None else float(frequency)
    results = tangling_by_layer(ds, wanted, frequency=hz, n_components=n_components)
    if not results:
        raise AnalysisError(
            f"dataset {ds.path} has none of the layers {wanted}; "
            f"it has: {', '.join(ds.step_fields)}"
        )
    csv, per_ep, js, png = output_files(out, "tangling", ".csv", "_episodes.csv", ".json", ".png")
    write_tangling(results, csv)
    write_tangling(results, per_ep, per_episode=True)
    write_tangling(results, js)
    figures.plot_tangling(results, title=f"tangling ({hz:g} Hz)", path=png)
    numbers = {
        "frequency_hz": hz,
        "n_components": n_components,
        "layers": {k: {"mean": r.mean, "sem": r.sem} for k, r in results.items()},
    }
    lines = ["tangling Q (mean ± SEM over episodes):"] + [
        f"  {k:<12} {r.mean:.4g} ± {r.sem:.2g}" for k, r in results.items()
    ]
    return Section("tangling", numbers, [csv, per_ep, js, png], lines)


def run_umap(
    ds: RolloutDataset,
    out: str | os.PathLike,
    *,
    layers: Sequence[str] | None = None,
    condition_field: str | None = None,
    max_rows: int | None = None,
    seed: int = 0,
) -> Section:
    """Figure 6A: 3D UMAP of each layer's first 25 PCs (steps > 13), coloured by condition and
    phase; skipped, with the install hint, when umap-learn is absent."""
    from curriculum_rl.analysis import embedding

    out = Path(out)
    try:
        embedding.require_umap()
    except embedding.UMAPMissing as exc:
        raise AnalysisError(str(exc)) from None
    wanted = [k for k in (layers or embedding.DEFAULT_LAYERS) if k in ds.step_fields]
    if not wanted:
        names = ", ".join(layers or embedding.DEFAULT_LAYERS)
        raise AnalysisError(missing_field_message(ds, f"any of the layers {names}"))
    group = class_field(ds, condition_field) or (
        "condition" if "condition" in ds.episode_fields else None
    )
    rows = embedding.MAX_ROWS if max_rows is None else (max_rows or None)
    result = embedding.embed_layers(ds, wanted, condition_field=group, max_rows=rows, seed=seed)
    npz, js, png = output_files(out, "umap", ".npz", ".json", ".png")
    result.write(npz)
    result.write_json(js)
    figures.plot_umap(result, path=png)
    numbers = result.to_dict()
    lines = [
        f"UMAP (PCA {result.params['n_pca']} -> 3D, steps > {result.params['after_step']}; "
        f"{numbers['rows']} steps of {numbers['n_episodes']} episodes; colour: {group or '-'}, "
        f"{result.phase_label}):"
    ]
    for k, v in result.layers.items():
        sil = "" if np.isnan(v.silhouette) else f", silhouette of {group} {v.silhouette:.3f}"
        lines.append(f"  {k:<12} PCA EV {v.pca_explained:.3f}{sil} ({v.seconds:.0f} s)")
    return Section("umap", numbers, [npz, js, png], lines)


def decoding_targets(ds: RolloutDataset) -> list[str]:
    """Per-episode decoding targets: the paper's (masses, sizes, frictions, radii) where
    present, then every other numeric scalar task parameter that varies."""
    from curriculum_rl.analysis.decoding import DEFAULT_EPISODE_TARGETS

    recorded = ds.attrs.get("episode_record_fields")
    candidates = list(DEFAULT_EPISODE_TARGETS) + [
        k for k in (recorded or []) if k not in DEFAULT_EPISODE_TARGETS
    ]
    targets = []
    for name in candidates:
        if name not in ds.episode_fields or name in ("condition", "condition_index"):
            continue
        values = ds.episode_field(name)
        numeric = values.dtype.kind in "iuf" and values.ndim == 1
        if numeric and np.isfinite(values).all() and np.ptp(values) > 0:
            targets.append(name)
    return targets


def run_decoding(
    ds: RolloutDataset,
    out: str | os.PathLike,
    *,
    layers: Sequence[str] | None = None,
    targets: Sequence[str] | None = None,
    condition_field: str | None = None,
    max_rows: int | None = DEFAULT_MAX_ROWS,
    group_by_episode: bool = False,
    seed: int = 0,
    standardize: bool = False,
    shuffle: bool = True,
) -> Section:
    """Figure 6C: linear decoding (R^2) of task parameters and joint states, and logistic
    decoding (accuracy) of the condition, from every layer (reference protocol; see
    :func:`~curriculum_rl.analysis.decoding.decode_layers` for ``standardize`` and ``shuffle``)."""
    from curriculum_rl.analysis.decoding import DEFAULT_LAYERS, decode_layers

    out = Path(out)
    wanted = [k for k in (DEFAULT_LAYERS if layers is None else layers) if k in ds.step_fields]
    if not wanted:
        names = ", ".join(layers or DEFAULT_LAYERS)
        raise AnalysisError(missing_field_message(ds, f"any of the layers {names}"))
    chosen = decoding_targets(ds) if targets is None else list(targets)
    for name in chosen:
        if name not in ds.episode_fields:
            raise AnalysisError(f"dataset {ds.path} has no episode field {name!r}")
    group = class_field(ds, condition_field)
    table = decode_layers(
        ds,
        wanted,
        episode_targets=chosen,
        class_target=group,
        max_rows=max_rows,
        seed=seed,
        group_by_episode=group_by_episode,
        standardize=standardize,
        shuffle=shuffle,
    )
    if not table.targets:
        raise AnalysisError(
            f"dataset {ds.path} has nothing to decode: no varying task parameter, no qpos/qvel "
            "and no condition with two or more values"
        )
    csv, js, png = output_files(out, "decoding", ".csv", ".json", ".png")
    table.write_csv(csv)
    table.write_json(js)
    figures.plot_decoding(table, kind="heatmap", title="decoding (R$^2$ / accuracy)", path=png)
    numbers = {
        "max_rows": max_rows,
        "group_by_episode": group_by_episode,
        "standardize": standardize,
        "shuffled_class_folds": shuffle,
        "scores": {
            layer: {t: {"metric": s.metric, "mean": s.mean, "std": s.std} for t, s in bt.items()}
            for layer, bt in table.scores.items()
        },
    }
    lines = [f"decoding ({'held-out episodes' if group_by_episode else 'shuffled steps'}), mean:"]
    lines.append("  " + " " * 12 + " ".join(f"{t[:10]:>10}" for t in table.targets))
    for layer, bt in table.scores.items():
        cells = [f"{bt[t].mean:>10.3f}" if t in bt else " " * 10 for t in table.targets]
        lines.append(f"  {layer:<12}" + " ".join(cells))
    return Section("decoding", numbers, [csv, js, png], lines)


def run_direction(
    ds: RolloutDataset,
    out: str | os.PathLike,
    *,
    condition_field: str | None = None,
    position: str = "qpos",
    pc_groups: Sequence[tuple[int, int]] | None = None,
    standardize: bool = False,
) -> Section:
    """Figure 4D: decoding the condition (rotation direction) from groups of pose PCs."""
    from curriculum_rl.analysis.direction import DEFAULT_PC_GROUPS, direction_decoding

    out = Path(out)
    require_field(ds, position)
    group = class_field(ds, condition_field)
    if group is None:
        raise AnalysisError(
            f"dataset {ds.path} has no condition to decode (no 'condition' or 'variant' "
            "episode field with two or more values)"
        )
    dims = int(np.prod(ds.shape(position)))
    if pc_groups is None:
        pc_groups = [g for g in DEFAULT_PC_GROUPS if g[1] <= dims] or [(0, min(3, dims))]
    result = direction_decoding(
        ds, position=position, condition_field=group, pc_groups=pc_groups, standardize=standardize
    )
    csv, js, png = output_files(out, "direction", ".csv", ".json", ".png")
    result.write_csv(csv)
    result.write_json(js)
    figures.plot_direction_decoding(result, title=f"{group} from {position} PCs", path=png)
    numbers = {
        "field": group,
        "chance": result.chance,
        "groups": {label: s.mean for label, s in zip(result.labels, result.scores, strict=True)},
    }
    text = ", ".join(f"{k} {v:.3f}" for k, v in numbers["groups"].items())
    lines = [f"{group} decoded from {position} PCs: {text} (chance {result.chance:.3f})"]
    return Section("direction", numbers, [csv, js, png], lines)
