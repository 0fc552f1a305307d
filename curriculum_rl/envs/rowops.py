"""Row-wise array operations for a batched env's per-step code, as plain ufunc calls.

Right after the physics of a batch the CPU caches hold MuJoCo's data, not the interpreter's,
and every array operation of the step's bookkeeping pays for that. A timing probe on this
project's 2-core box, right after stepping 16 MyoHand envs: a first ``np.einsum("ij,ij->i")``
on 16 rows took ~60 us, ``np.stack`` of three columns ~90 us and a BLAS ``v @ R.T`` ~55 us,
against ~20-30 us for the same results from ufuncs. The difference is the Python-level code
those functions run (argument parsing, dispatch, BLAS set-up), which is cold every step. These
helpers give the same numbers (to rounding) with ufuncs and basic indexing only; use them in
``step``/``reset`` paths, where a step's ~100 small operations otherwise cost a noticeable share
of the physics. They work along the last axes, so the same call serves a batch's rows (``[n,
k]``) and one env's (``[k]``, giving scalars), as the MyoHand envs' one-env steps use them.
"""

from __future__ import annotations

import numpy as np

_ADD = np.add.reduce


def row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``[...]`` dot products of the rows (last axis) of ``a`` and ``b`` (``[..., k]`` each)."""
    return _ADD(np.multiply(a, b), axis=-1)


def row_norm(a: np.ndarray) -> np.ndarray:
    """``[...]`` Euclidean norms of the rows (last axis) of ``a`` (``[..., k]``)."""
    return np.sqrt(_ADD(np.multiply(a, a), axis=-1))


def rotate_rows(v: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Vectors ``v`` (``[..., 3]``) rotated by ``rot`` (``[3, 3]``): ``v @ rot.T``."""
    return _ADD(np.multiply(v[..., None, :], rot), axis=-1)


def rotate_rows_each(v: np.ndarray, rots: np.ndarray) -> np.ndarray:
    """``[..., k, 3]`` vectors ``v`` rotated by per-row rotations ``rots`` (``[..., 3, 3]``):
    ``out[i, j] = rots[i] @ v[i, j]`` (no leading axes: one rotation for all ``k``)."""
    return _ADD(np.multiply(v[..., None, :], rots[..., None, :, :]), axis=-1)


def column_stack(*columns: np.ndarray) -> np.ndarray:
    """``np.stack(columns, axis=-1)`` as float64, for columns of one shape."""
    if getattr(columns[0], "ndim", 0) == 0:  # scalars: one call
        return np.array(columns, dtype=np.float64)
    out = np.empty((*np.shape(columns[0]), len(columns)))
    for j, column in enumerate(columns):
        out[..., j] = column
    return out


def any_true(mask: np.ndarray | np.bool_) -> bool:
    """Whether any of ``mask`` (a boolean array or scalar) is true: ``mask.any()`` without its
    Python-level wrapper."""
    return bool(mask) if mask.ndim == 0 else bool(np.count_nonzero(mask))
