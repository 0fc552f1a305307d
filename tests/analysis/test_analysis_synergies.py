"""PCA dimensionality under the 85%/95% convention, with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from curriculum_rl.analysis.synergies import (
    count_components,
    dimensionality,
    explained_variance_by,
    finite_difference,
    fit_pca,
    synergy_table,
    velocity_from,
)
from tests.analysis.synthetic import equal_variance_latents, orthonormal


def latent_signal(
    rng, n: int, k: int, dims: int, noise: float = 1e-6, variances=None
) -> np.ndarray:
    """Rows built from ``k`` orthogonal latent components in ``dims`` dimensions."""
    z = equal_variance_latents(rng, n, k)
    if variances is not None:
        z = z * np.sqrt(np.asarray(variances))
    return z @ orthonormal(rng, k, dims) + 3.0 + noise * rng.standard_normal((n, dims))


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5, 6])
def test_k_equal_latents_give_dimensionality_k(k):
    # Equal variances: k-1 PCs explain (k-1)/k <= 5/6 < 85%, k PCs explain ~100% > 95%.
    x = latent_signal(np.random.default_rng(k), 2000, k, 23)
    dim = dimensionality(x)
    assert dim.counts == (k, k)
    assert dim.mean == k
    assert dim.cumulative[k - 1] > 0.999999


def test_unequal_spectrum_counts_and_mean():
    # cumulative: 0.50, 0.80, 0.92, 0.97, 1.00 -> 3 PCs for > 85%, 4 for > 95%, mean 3.5
    x = latent_signal(np.random.default_rng(0), 3000, 5, 10, variances=[0.5, 0.3, 0.12, 0.05, 0.03])
    dim = dimensionality(x)
    np.testing.assert_allclose(dim.cumulative[:5], [0.5, 0.8, 0.92, 0.97, 1.0], atol=1e-6)
    assert dim.counts == (3, 4) and dim.mean == 3.5


def test_strict_threshold_and_ties():
    cum = np.array([0.5, 0.85, 0.95, 1.0])
    assert count_components(cum, 0.85) == 3  # "higher than": an exact tie does not count
    assert count_components(cum, 0.85, strict=False) == 2
    assert count_components(np.array([0.5, 0.8500000000000001, 1.0]), 0.85) == 3  # round-off
    assert count_components(cum, 1.0) == 4  # never exceeded: all components
    assert count_components(cum, 0.2) == 1


def test_pca_matches_sklearn_and_is_orthonormal():
    from sklearn.decomposition import PCA

    rng = np.random.default_rng(3)
    x = rng.standard_normal((500, 6)) @ rng.standard_normal((6, 6)) + 1.0
    ours, ref = fit_pca(x), PCA().fit(x)
    np.testing.assert_allclose(
        ours.explained_variance_ratio, ref.explained_variance_ratio_, rtol=1e-8
    )
    np.testing.assert_allclose(ours.explained_variance, ref.explained_variance_, rtol=1e-8)
    np.testing.assert_allclose(np.abs(ours.components @ ref.components_.T), np.eye(6), atol=1e-6)
    np.testing.assert_allclose(ours.components @ ours.components.T, np.eye(6), atol=1e-12)
    np.testing.assert_allclose(ours.inverse_transform(ours.transform(x)), x, atol=1e-10)
    # blockwise covariance accumulation gives the same answer
    np.testing.assert_allclose(fit_pca(x, block_rows=7).explained_variance, ours.explained_variance)


def test_explained_variance_by_own_and_other_pca():
    rng = np.random.default_rng(4)
    a = latent_signal(rng, 1000, 3, 8, variances=[0.6, 0.3, 0.1])
    pca = fit_pca(a)
    ev = explained_variance_by(pca, a)
    assert ev[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(ev[1:], pca.cumulative, atol=1e-9)
    # data living in the subspace of a's last PCs is explained only once those are included
    b = rng.standard_normal((500, 2)) @ pca.components[5:7] + pca.mean
    ev_b = explained_variance_by(pca, b)
    assert ev_b[5] < 0.01 and ev_b[7] == pytest.approx(1.0)


def test_cross_task_explained_variance_about_the_other_tasks_mean():
    """F8, Figure 5: EV(n) = 1 - SSE_n / sum ||x - mu_other||^2 by default; about="own"
    divides by the variance about x's own mean (the behaviour before)."""
    a = np.array([[1.0, 0.5], [-1.0, 0.5], [1.0, -0.5], [-1.0, -0.5]])  # mean 0, PCs e1, e2
    pca = fit_pca(a)
    np.testing.assert_allclose(pca.components, np.eye(2), atol=1e-12)
    b = np.array([[3.0, 1.0], [5.0, 1.0], [3.0, 3.0], [5.0, 3.0]])  # mean (4, 2)
    # about a's mean 0: sum ||b||^2 = 88; on e1 the residual is b's second column: 1+1+9+9 = 20
    np.testing.assert_allclose(explained_variance_by(pca, b), [0.0, 1 - 20 / 88, 1.0])
    # about b's own mean: sum ||b - (4, 2)||^2 = 8
    np.testing.assert_allclose(
        explained_variance_by(pca, b, about="own"), [1 - 88 / 8, 1 - 20 / 8, 1.0]
    )
    with pytest.raises(ValueError, match="about must be"):
        explained_variance_by(pca, b, about="mine")


def test_muscle_synergies_read_the_excitation_by_default(write_dataset):
    """F8: the reference's muscle_act was env.last_ctrl, our ctrl (2 equal latents here);
    muscle_signal="activation" reads muscle_act (3 latents), the default before."""
    rng = np.random.default_rng(8)
    basis = orthonormal(rng, 3, 6)
    ctrl = equal_variance_latents(rng, 200, 2) @ basis[:2] + 0.5
    act = equal_variance_latents(rng, 200, 3) @ basis + 0.5
    ds = write_dataset([({"ctrl": ctrl, "muscle_act": act}, {})], float_dtype=None)
    assert synergy_table(ds).results["muscle_activation"]["all"].counts == (2, 2)
    old = synergy_table(ds, muscle_signal="activation")
    assert old.results["muscle_activation"]["all"].counts == (3, 3)


def test_finite_difference_scale():
    t = np.arange(50)[:, None] * 0.025
    pos = np.hstack([2.0 * t, -t])
    (vel,) = finite_difference([pos], 0.025)
    np.testing.assert_allclose(vel, np.tile([2.0, -1.0], (50, 1)), atol=1e-12)
    (fwd,) = finite_difference([pos], 0.025, scheme="forward")
    assert fwd.shape == (49, 2)


def test_synergy_table_per_condition(write_dataset, tmp_path):
    rng = np.random.default_rng(5)
    basis = orthonormal(rng, 5, 12)
    episodes = []
    for e in range(8):
        cw = e % 2 == 0
        k = 2 if cw else 4
        z = equal_variance_latents(rng, 100, k)
        qpos = z @ basis[:k] + 1e-6 * rng.standard_normal((100, 12))
        steps = {
            "qpos": qpos,
            "qvel": np.gradient(qpos, 0.025, axis=0),
            "ctrl": rng.uniform(size=(100, 4)),
            "muscle_act": rng.uniform(size=(100, 4)),
        }
        episodes.append((steps, {"condition": "cw" if cw else "ccw"}))
    ds = write_dataset(episodes, float_dtype=None)
    table = synergy_table(ds)
    assert set(table.results) == {"position", "velocity", "muscle_activation"}
    assert set(table.results["position"]) == {"cw", "ccw", "all"}
    assert table.results["position"]["cw"].counts == (2, 2)
    assert table.results["position"]["ccw"].counts == (4, 4)
    both = dimensionality(ds.field("qpos"))
    assert table.results["position"]["all"].counts == both.counts
    rows = table.rows()
    assert [r["threshold"] for r in rows] == ["0.85", "0.95", "average"]
    assert rows[2]["position/cw"] == 2.0 and rows[0]["position/ccw"] == 4
    text = table.write_csv(tmp_path / "t3.csv").read_text().splitlines()
    assert text[0].startswith("threshold,position/")
    data = json.loads(table.write_json(tmp_path / "t3.json").read_text())
    assert data["results"]["position"]["cw"]["mean"] == 2.0
    # a velocity computed from positions gives the same ratios as the stored one (scale-free)
    alt = synergy_table(ds, {"velocity": velocity_from("qpos", dt=0.0025)}, condition_field=None)
    np.testing.assert_allclose(
        alt.results["velocity"]["all"].explained_variance_ratio,
        table.results["velocity"]["all"].explained_variance_ratio,
        atol=1e-9,
    )
    # missing fields are skipped, column selections work
    sub = synergy_table(ds, {"pos3": ("qpos", slice(0, 3)), "none": "no_such_field"})
    assert set(sub.results) == {"pos3"}
