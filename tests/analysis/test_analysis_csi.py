"""Control subspace inactivation: projector identities and the sweep driver."""

from __future__ import annotations

import numpy as np
import pytest

from curriculum_rl.analysis.csi import (
    action_pca,
    csi_sweep,
    kept_components,
    make_projector,
    sem,
)
from curriculum_rl.analysis.synergies import fit_pca

M = 6


@pytest.fixture
def actions():
    """Correlated actions inside the action space (so clipping them changes nothing)."""
    rng = np.random.default_rng(0)
    a = 0.08 * rng.standard_normal((400, M)) @ rng.standard_normal((M, M)) + 0.03
    assert np.abs(a).max() < 1.0
    return a.astype(np.float32)


def test_orderings():
    np.testing.assert_array_equal(kept_components(5, 0, "best_to_worst"), np.arange(5))
    np.testing.assert_array_equal(kept_components(5, 2, "best_to_worst"), [0, 1, 2])
    np.testing.assert_array_equal(kept_components(5, 2, "worst_to_best"), [2, 3, 4])
    assert kept_components(5, 5, "worst_to_best").size == 0
    with pytest.raises(ValueError):
        kept_components(5, 6)
    with pytest.raises(ValueError):
        kept_components(5, 1, "sideways")


@pytest.mark.parametrize("order", ["best_to_worst", "worst_to_best"])
@pytest.mark.parametrize("keep_mean", [True, False])
def test_remove_none_is_identity_and_remove_all_is_constant(actions, order, keep_mean):
    pca = fit_pca(actions)
    none = make_projector(pca, 0, order, keep_mean=keep_mean)
    out = none(actions)
    assert out.dtype == actions.dtype
    np.testing.assert_array_equal(out, actions)  # exactly the policy's own actions
    everything = make_projector(pca, M, order, keep_mean=keep_mean)(actions)
    want = pca.mean if keep_mean else np.zeros(M)
    np.testing.assert_allclose(everything, np.broadcast_to(want, actions.shape), atol=1e-6)
    assert np.ptp(everything, axis=0).max() == 0.0  # one constant action


def test_projection_properties(actions):
    pca = fit_pca(actions)
    p = make_projector(pca, 2, "best_to_worst")
    a = actions.astype(np.float64)
    out = p(a)
    np.testing.assert_allclose(p(out), out, atol=1e-10)  # idempotent
    np.testing.assert_allclose((out - pca.mean) @ pca.components[4:].T, 0, atol=1e-10)
    np.testing.assert_allclose(a @ p.projection_matrix + p.offset, out, atol=1e-10)
    # Equation 2 literally: sum over kept i of <a, w_i> w_i
    eq2 = make_projector(pca, 2, "worst_to_best", keep_mean=False)
    w = pca.components
    manual = sum(np.outer(a @ w[i], w[i]) for i in range(2, M))
    np.testing.assert_allclose(eq2(a), manual, atol=1e-10)
    # a single action vector works too
    np.testing.assert_allclose(p(a[0]), out[0], atol=1e-12)


def test_sweep_mean_and_sem(actions):
    pca = fit_pca(actions)
    episodes = np.array_split(actions.astype(np.float64), 4)

    def evaluate(project):  # "solved fraction": 1 - relative reconstruction error per episode
        return np.array(
            [
                1.0 - np.linalg.norm(project(ep) - ep) / np.linalg.norm(ep - pca.mean)
                for ep in episodes
            ]
        )

    seen = []
    best = csi_sweep(pca, evaluate, label="self", on_point=lambda k, m, s: seen.append(k))
    worst = csi_sweep(pca, evaluate, order="worst_to_best")
    assert seen == list(range(M + 1))
    np.testing.assert_array_equal(best.k_removed, np.arange(M + 1))
    np.testing.assert_array_equal(best.n_kept, M - np.arange(M + 1))
    assert best.mean[0] == pytest.approx(1.0) and best.mean[-1] == pytest.approx(0.0, abs=1e-6)
    assert np.all(np.diff(best.mean) <= 1e-12)  # removing more never helps
    assert np.all(best.mean[1:-1] > worst.mean[1:-1])  # the high-variance PCs matter more
    v = best.values[2]
    assert best.sem[2] == pytest.approx(v.std(ddof=1) / 2.0)
    rows = best.rows()
    assert rows[0]["n_kept"] == M and rows[0]["label"] == "self" and rows[0]["n_episodes"] == 4
    part = csi_sweep(pca, evaluate, k_removed=[0, 3])
    np.testing.assert_array_equal(part.n_kept, [M, M - 3])


def test_sem_small_samples():
    assert np.isnan(sem(np.array([0.3])))
    assert sem(np.array([0.0, 1.0])) == pytest.approx(0.5)


def test_action_pca_from_datasets(write_dataset):
    rng = np.random.default_rng(1)
    eps_a = [({"action": rng.standard_normal((20, 4))}, {}) for _ in range(3)]
    eps_b = [({"action": 5 + rng.standard_normal((10, 4))}, {}) for _ in range(2)]
    a, b = write_dataset(eps_a, "a.h5"), write_dataset(eps_b, "b.h5")
    pa = action_pca(a)
    assert pa.n_samples == 60 and pa.n_components == 4
    assert action_pca(a, episodes=[0]).n_samples == 20
    pooled = action_pca([a, b], actions="raw")
    assert pooled.n_samples == 80
    np.testing.assert_allclose(
        pooled.mean, np.concatenate([a.field("action"), b.field("action")]).mean(0), rtol=1e-6
    )
    clipped = action_pca([a, b])  # default: the pooled actions clipped to [-1, 1]
    want = np.clip(np.concatenate([a.field("action"), b.field("action")]), -1, 1).mean(0)
    np.testing.assert_allclose(clipped.mean, want, rtol=1e-6)
    # cross-task: a projector from a's PCs applied to b's actions
    out = make_projector(pa, 4)(b.field("action"))
    np.testing.assert_allclose(out, pa.mean + 0 * out, atol=1e-6)


def _hand_pca(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and components (rows, best first) of ``x`` from ``np.cov`` + ``eigh``."""
    w, v = np.linalg.eigh(np.cov(x, rowvar=False))
    return x.mean(axis=0), v[:, np.argsort(w)[::-1]].T


def test_csi_clipping_follows_the_reference(write_dataset):
    """F8: PCs of the clipped actions, the clipped action projected, the projection sent
    unclipped (default); ``actions="raw", send="clipped"`` is the behaviour before."""
    rng = np.random.default_rng(7)
    raw = 1.5 * rng.standard_normal((300, 3)) @ np.array([[1, 0.8, 0], [0, 1, 0.5], [0, 0, 1]])
    assert (np.abs(raw) > 1).mean() > 0.3  # a policy whose mean often leaves the action space
    ds = write_dataset([({"action": raw}, {})], float_dtype=None)
    clipped = np.clip(raw, -1, 1)
    mu, comps = _hand_pca(clipped)
    pca = action_pca(ds)
    np.testing.assert_allclose(pca.mean, mu, atol=1e-12)
    np.testing.assert_allclose(np.abs(pca.components @ comps.T), np.eye(3), atol=1e-9)
    # one component removed: project clip(a) on the first two PCs around mu; no output clip
    c2 = pca.components[:2]
    want = ((clipped - mu) @ c2.T) @ c2 + mu
    out = make_projector(pca, 1)(raw)
    np.testing.assert_allclose(out, want, atol=1e-12)
    assert (np.abs(out) > 1).any()  # sent unclipped, as MyoSuite received them
    np.testing.assert_array_equal(make_projector(pca, 0)(raw), clipped)  # nothing removed
    # the behaviour before: PCs and projection of the raw mean, the projection clipped
    mu_r, comps_r = _hand_pca(raw)
    old_pca = action_pca(ds, actions="raw")
    np.testing.assert_allclose(old_pca.mean, mu_r, atol=1e-12)
    np.testing.assert_allclose(np.abs(old_pca.components @ comps_r.T), np.eye(3), atol=1e-9)
    c2 = old_pca.components[:2]
    old = make_projector(old_pca, 1, actions="raw", send="clipped")(raw)
    np.testing.assert_allclose(old, np.clip(((raw - mu_r) @ c2.T) @ c2 + mu_r, -1, 1), atol=1e-12)
    np.testing.assert_array_equal(make_projector(old_pca, 0, actions="raw")(raw), raw)
    with pytest.raises(ValueError, match="unknown send"):
        make_projector(pca, 1, send="sideways")
    with pytest.raises(ValueError, match="unknown actions"):
        action_pca(ds, actions="scaled")
    result = csi_sweep(pca, lambda project: np.ones(2), k_removed=[0, 1], send="clipped")
    assert result.actions == "clipped" and result.send == "clipped"
