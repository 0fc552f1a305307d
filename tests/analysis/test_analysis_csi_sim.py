"""CSI in the simulator on a tiny pointmass checkpoint: removing nothing is the policy's own
evaluation (same seed, bit for bit), removing everything gives a constant action."""

from __future__ import annotations

import numpy as np
import pytest

from curriculum_rl.analysis.csi import action_pca, make_projector
from curriculum_rl.analysis.csi_runner import ProjectedEvaluation, simulate_csi
from curriculum_rl.analysis.dataset import RolloutDataset
from curriculum_rl.analysis.recorder import checkpoint_context
from curriculum_rl.analysis.synergies import fit_pca
from curriculum_rl.train.evaluation import run_episodes


@pytest.fixture
def setup(tiny_checkpoint, tiny_recording):
    ctx = checkpoint_context(tiny_checkpoint)
    with RolloutDataset(tiny_recording) as ds:
        pca = action_pca(ds)
    return ctx, pca


def _plain(ctx, variant, episodes, seed, num_envs=3, transform=None, on_step=None):
    _, params = ctx.variant(variant)
    env = ctx.make_env(num_envs, params, seed)
    try:
        env.set_params(params)
        return run_episodes(
            env, ctx.actor, episodes, seed, action_transform=transform, on_step=on_step, exact=True
        )
    finally:
        env.close()


def test_removing_no_component_is_the_policys_own_evaluation(setup):
    ctx, pca = setup
    results = simulate_csi(ctx, pca, on="near,far", episodes=4, num_envs=3, seed=5)
    near, far = _plain(ctx, "near", 4, 5), _plain(ctx, "far", 4, 6)
    own = np.concatenate([near["solved_fraction"], far["solved_fraction"]])
    for order, r in results.items():
        assert list(r.k_removed) == [0, 1, 2] and list(r.n_kept) == [2, 1, 0]
        np.testing.assert_array_equal(r.values[0], own)
        assert r.mean[0] == own.mean()
        assert r.values[0].size == 8 and np.isfinite(r.sem).all(), order
    # the all-removed point is one evaluation shared by both orders
    np.testing.assert_array_equal(
        results["best_to_worst"].values[-1], results["worst_to_best"].values[-1]
    )
    # every statistic matches, not just the (possibly saturated) solved fraction
    evaluation = ProjectedEvaluation(ctx, "far", episodes=4, num_envs=3, seed=6)
    try:
        stats = evaluation.stats(make_projector(pca, 0))
    finally:
        evaluation.close()
    for key, values in far.items():
        np.testing.assert_array_equal(stats[key], values, err_msg=key)


def test_removing_every_component_gives_a_constant_action(setup):
    ctx, pca = setup
    actions = []
    project = make_projector(pca, pca.n_components, "worst_to_best")
    _plain(ctx, "far", 3, 0, transform=project, on_step=lambda s: actions.append(s["action"]))
    actions = np.concatenate(actions)
    assert np.ptp(actions, axis=0).max() == 0.0
    np.testing.assert_allclose(actions[0], pca.mean, atol=1e-6)
    origin = make_projector(pca, pca.n_components, keep_mean=False)
    np.testing.assert_array_equal(origin(actions), np.zeros_like(actions))


def test_each_point_counts_the_action_entries_sent_outside_the_action_space(setup):
    ctx, pca = setup
    sent = []
    transform = make_projector(pca, 0, actions="raw")  # the raw mean, unchanged
    _plain(ctx, "far", 3, 0, transform=transform, on_step=lambda s: sent.append(s["action"]))
    want = float((np.abs(np.concatenate(sent)) > 1).mean())
    raw = simulate_csi(
        ctx, pca, on="far", episodes=3, seed=0, orders=["best_to_worst"], actions="raw"
    )
    assert raw["best_to_worst"].beyond_bounds[0] == pytest.approx(want)
    clipped = simulate_csi(ctx, pca, on="far", episodes=3, seed=0, orders=["best_to_worst"])
    beyond = clipped["best_to_worst"].beyond_bounds
    assert beyond.shape == (pca.n_components + 1,) and beyond[0] == 0.0  # clip(a) itself
    assert np.all((beyond >= 0) & (beyond <= 1))
    rows = clipped["best_to_worst"].rows()
    assert rows[0]["beyond_bounds"] == 0.0 and clipped["best_to_worst"].send == "unclipped"
    # PCs whose mean lies outside the action space: removing everything sends only that mean
    far = fit_pca(np.random.default_rng(0).standard_normal((50, 2)) + 3.0)
    out = simulate_csi(ctx, far, on="far", episodes=2, orders=["best_to_worst"], k_removed=[0, 2])
    np.testing.assert_array_equal(out["best_to_worst"].beyond_bounds, [0.0, 1.0])


def test_pcs_of_another_size_are_refused(setup):
    ctx, _ = setup
    other = fit_pca(np.random.default_rng(0).standard_normal((50, 3)))
    with pytest.raises(ValueError, match="dimension 3 but task 'pointmass' has 2 actions"):
        simulate_csi(ctx, other, on="far", episodes=1, num_envs=1)
