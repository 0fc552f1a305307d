"""Row-wise array operations for a batched env's per-step code, as plain ufunc calls.

Right after the physics of a batch the CPU caches hold MuJoCo's data, not the interpreter's,
and every array operation of the step's bookkeeping pays for that. A timing probe on this
project's 2-core box, right after stepping 16 MyoHand envs: a first ``np.einsum("ij,ij->i")``
on 16 rows took ~60 us, ``np.stack`` of three columns ~90 us and a BLAS ``v @ R.T`` ~55 us,
against ~20-30 us for the same results from ufuncs. The difference is the Python-level code
those functions run (argument parsing, dispatch, BLAS set-up), which is cold every step. These
helpers give the same numbers (to rounding) with ufuncs and basic indexing only; use them in
``step``/``reset`` paths, where a step's ~100 small operations otherwise cost a noticeable share
of the physics.
"""

from __future__ import annotations

import numpy as np

_ADD = np.add.reduce


def row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``[n]`` dot products of the rows of ``a`` and ``b`` (``[n, k]`` each)."""
    return _ADD(np.multiply(a, b), axis=1)


def row_norm(a: np.ndarray) -> np.ndarray:
    """``[n]`` Euclidean norms of the rows of ``a`` (``[n, k]``)."""
    return np.sqrt(_ADD(np.multiply(a, a), axis=1))


def rotate_rows(v: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Vectors ``v`` (``[..., 3]``) rotated by ``rot`` (``[3, 3]``): ``v @ rot.T``."""
    return _ADD(np.multiply(v[..., None, :], rot), axis=-1)


def rotate_rows_each(v: np.ndarray, rots: np.ndarray) -> np.ndarray:
    """``[n, k, 3]`` vectors ``v`` rotated by per-row rotations ``rots`` (``[n, 3, 3]``):
    ``out[i, j] = rots[i] @ v[i, j]``."""
    return _ADD(np.multiply(v[:, :, None, :], rots[:, None, :, :]), axis=3)


def column_stack(*columns: np.ndarray) -> np.ndarray:
    """``np.stack(columns, axis=-1)`` as float64, for columns of one shape."""
    out = np.empty((*np.shape(columns[0]), len(columns)))
    for j, column in enumerate(columns):
        out[..., j] = column
    return out
