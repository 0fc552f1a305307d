"""Shared definitions of the rollout file format (see :mod:`curriculum_rl.analysis.dataset`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from curriculum_rl.analysis.extra import required_for

with required_for("reading and writing rollout datasets (curriculum_rl.analysis.dataset)"):
    import h5py

FORMAT_NAME = "curriculum_rl.rollouts"
FORMAT_VERSION = 1

EpisodeSelection = Sequence[int] | np.ndarray | None
"""Episode indices (any order) or a boolean mask over episodes; ``None`` means all."""

# HDF5 chunk cache per open dataset. The writer's must hold the partially filled last chunk
# (512 KiB by default); it also bounds the writer's memory at ~fields x this, whatever the length.
WRITE_CACHE_BYTES = 2 << 20
CACHE_BYTES = 4 << 20
CACHE_SLOTS = 10007


def encode_key(name: str) -> str:
    """The HDF5 dataset name for a field name (``/`` and ``%`` percent-encoded)."""
    if not name:
        raise ValueError("field names must be non-empty")
    return name.replace("%", "%25").replace("/", "%2F")


def decode_key(key: str) -> str:
    """Inverse of :func:`encode_key`."""
    return key.replace("%2F", "/").replace("%25", "%")


@dataclass(frozen=True)
class FieldSpec:
    """Shape (after the leading step/episode axis) and storage dtype of one field."""

    shape: tuple[int, ...]
    dtype: np.dtype


def as_array(value: Any) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind in "US":  # store text as variable-length UTF-8
        arr = arr.astype(object)
    return arr


def storage_dtype(dtype: Any) -> np.dtype:
    dt = np.dtype(dtype)
    return np.dtype(object) if dt.kind in "USO" else dt


def spec_from(arr: np.ndarray, float_dtype: np.dtype | None, per_step: bool) -> FieldSpec:
    shape = arr.shape[1:] if per_step else arr.shape
    dtype = arr.dtype
    if dtype.kind == "f" and float_dtype is not None and per_step:
        dtype = np.dtype(float_dtype)
    if dtype.kind not in "biufO":
        raise TypeError(f"unsupported dtype {dtype} (numbers, booleans and strings only)")
    return FieldSpec(tuple(int(s) for s in shape), dtype)


def h5_dtype(spec: FieldSpec) -> Any:
    return h5py.string_dtype("utf-8") if spec.dtype.kind == "O" else spec.dtype
