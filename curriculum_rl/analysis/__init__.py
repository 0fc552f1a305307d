"""The paper's policy-analysis toolkit, for any task's rollout dataset.

Modules (each imported on first use, so ``import curriculum_rl.analysis`` stays cheap):

=====================  =============================================================================
``dataset``            the HDF5 rollout format (documented there): :class:`RolloutWriter`
                       (``writer``), :class:`RolloutDataset` (``reader``), JSON/CSV (``results``)
``recorder``           :func:`record_rollouts`: a checkpoint's deterministic rollouts into a dataset
``presets``            named recordings (``baoding_sv``, ``baoding_lv``, a plugin's own)
``synergies``          PCA, 85%/95% dimensionality, Table 3 (:func:`synergy_table`)
``csi``                control subspace inactivation: projectors and the sweep driver
``csi_runner``         CSI in the simulator (:func:`simulate_csi`, :func:`run_csi`)
``muscles``            active muscles vs activation threshold
``tangling``           tangling Q per time step, per episode, per layer
``embedding``          3D UMAP of each layer, coloured by condition and phase (needs umap-learn)
``signals``            which recorded signal is read: clipped action, muscle excitation (``ctrl``)
``decoding``           linear/logistic decoding per layer
``direction``          rotation-direction decoding from pose PCs
``figures``            matplotlib figures for each analysis (PNG)
``report_sections``    the report's sections: one function per analysis writing numbers
                       + figure into a directory (each ``curriculum-rl-analyze`` analysis command)
``report``             :func:`make_report`: everything over one checkpoint, with an index
``cli``                the ``curriculum-rl-analyze`` command
``extra``              the ``analysis`` extra's packages; the one-line error when one is missing
=====================  =============================================================================

Example:
    >>> from curriculum_rl.analysis import RolloutDataset, synergy_table  # doctest: +SKIP
    >>> synergy_table(RolloutDataset("baoding_sv.h5")).write_csv("table3.csv")  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "dataset": ("RolloutWriter", "RolloutDataset", "write_json", "write_csv"),
    "synergies": (
        "PCAResult",
        "fit_pca",
        "count_components",
        "Dimensionality",
        "dimensionality",
        "explained_variance_by",
        "velocity_from",
        "SynergyTable",
        "synergy_table",
    ),
    "csi": (
        "action_pca",
        "kept_components",
        "SubspaceProjector",
        "projector",
        "make_projector",
        "CSIResult",
        "csi_sweep",
    ),
    "muscles": ("ActiveMuscles", "active_muscles_curve", "active_muscles"),
    "tangling": (
        "trajectory_tangling",
        "episode_tangling",
        "TanglingResult",
        "layer_tangling",
        "tangling_by_layer",
        "write_tangling",
    ),
    "decoding": (
        "Score",
        "linear_decoding",
        "logistic_decoding",
        "DecodingTable",
        "decode_layers",
    ),
    "direction": ("DirectionDecoding", "direction_decoding"),
    "embedding": ("UMAPResult", "embed_layers"),
    "recorder": ("record_rollouts", "RecordingResult"),
    "activations": ("policy_layers", "layer_names"),
    "presets": ("Preset", "presets_for", "resolve_preset"),
    "csi_runner": ("simulate_csi", "run_csi"),
    "report": ("make_report",),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
_MODULES = (
    *_EXPORTS,
    "figures",
    "report_sections",
    "cli",
    "extra",
    "writer",
    "reader",
    "results",
    "signals",
)

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    if name in _MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__, *_MODULES})
