"""The ufunc row operations give what the numpy functions they stand in for give."""

from __future__ import annotations

import numpy as np
import pytest

from curriculum_rl.envs import rowops


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def test_row_dot_and_norm_match_einsum(rng: np.random.Generator) -> None:
    a, b = rng.normal(size=(2, 16, 39))
    np.testing.assert_allclose(rowops.row_dot(a, b), np.einsum("ij,ij->i", a, b), rtol=1e-13)
    np.testing.assert_allclose(rowops.row_norm(a), np.linalg.norm(a, axis=1), rtol=1e-13)


def test_rotations_match_matmul(rng: np.random.Generator) -> None:
    rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    v = rng.normal(size=(16, 3))
    np.testing.assert_allclose(rowops.rotate_rows(v, rot), v @ rot.T, atol=1e-14)
    batch = rng.normal(size=(4, 16, 3))  # leading dims are kept
    np.testing.assert_allclose(rowops.rotate_rows(batch, rot), batch @ rot.T, atol=1e-14)
    rots = np.linalg.qr(rng.normal(size=(16, 3, 3)))[0]
    pairs = rng.normal(size=(16, 2, 3))
    expected = np.einsum("nij,nkj->nki", rots, pairs)
    np.testing.assert_allclose(rowops.rotate_rows_each(pairs, rots), expected, atol=1e-14)


def test_column_stack_matches_stack_and_casts_to_float(rng: np.random.Generator) -> None:
    x, y = rng.normal(size=(2, 16))
    flags = x > 0
    out = rowops.column_stack(x, flags, -y)
    assert out.dtype == np.float64 and out.shape == (16, 3)
    np.testing.assert_array_equal(out, np.stack([x, flags.astype(float), -y], axis=1))
    grid = rng.normal(size=(2, 4, 5))
    np.testing.assert_array_equal(rowops.column_stack(*grid), np.stack(list(grid), axis=-1))
