"""Synthetic signals with known structure for the analysis tests."""

from __future__ import annotations

import numpy as np


def orthonormal(rng: np.random.Generator, rows: int, cols: int) -> np.ndarray:
    """``[rows, cols]`` with orthonormal rows (rows <= cols)."""
    q, _ = np.linalg.qr(rng.standard_normal((cols, rows)))
    return q.T


def equal_variance_latents(rng: np.random.Generator, n: int, k: int) -> np.ndarray:
    """``[n, k]`` centred columns, mutually orthogonal, each with the same variance (exactly)."""
    z = rng.standard_normal((n, k))
    z -= z.mean(axis=0)
    q, _ = np.linalg.qr(z)  # orthonormal columns, still centred (span of centred columns)
    return q * np.sqrt(n)
