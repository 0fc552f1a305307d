"""Uniform draws in a task's ranges from ``U(0, 1)`` variates.

The hand tasks draw all of an episode's uniforms in one generator call, in a fixed layout, and
scale them afterwards, so the random stream never depends on the params.
"""

from __future__ import annotations

import numpy as np


def scale(u: float | np.ndarray, bounds: tuple[float, float]) -> float | np.ndarray:
    """``U(lo, hi)`` from ``U(0, 1)`` draw(s) ``u``; exactly ``lo`` when ``lo == hi``."""
    lo, hi = bounds
    if lo == hi:
        return lo if np.ndim(u) == 0 else np.full(np.shape(u), float(lo))
    return lo + (hi - lo) * u


def scale_each(u: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``U(low, high)`` per element from ``U(0, 1)`` draws ``u`` (exact where ``low == high``)."""
    return np.where(low == high, low, low + (high - low) * u)
