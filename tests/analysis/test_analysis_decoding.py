"""Linear/logistic decoding per layer and rotation-direction decoding, with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from curriculum_rl.analysis.decoding import decode_layers, linear_decoding, logistic_decoding
from curriculum_rl.analysis.direction import direction_decoding


def test_linear_decoding_of_a_linear_function_and_of_noise():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((1000, 16))
    y = x @ rng.standard_normal(16) + 2.0
    s = linear_decoding(x, y)
    assert s.metric == "r2" and s.fold_scores.shape == (5, 1)
    assert s.mean > 0.999999 and s.std < 1e-6
    noise = linear_decoding(x, rng.standard_normal(1000))
    assert noise.mean < 0.05
    multi = linear_decoding(x, np.column_stack([y, -3 * y + 1, rng.standard_normal(1000)]))
    np.testing.assert_allclose(multi.per_output_mean[:2], 1.0, atol=1e-6)
    assert multi.per_output_mean[2] < 0.05
    assert multi.mean == pytest.approx(multi.per_output_mean.mean())


def test_gram_solver_matches_sklearn():
    rng = np.random.default_rng(5)
    x = rng.standard_normal((900, 12)) * np.logspace(-2, 2, 12) + 1e3  # scales and big offsets
    x = np.column_stack([x, x[:, 0] + x[:, 1], np.zeros(900)])  # collinear and constant columns
    y = np.column_stack([x[:, :5] @ rng.standard_normal(5), rng.standard_normal(900)])
    y[:, 0] += 0.1 * rng.standard_normal(900)
    groups = np.repeat(np.arange(30), 30)
    for kw in ({}, {"groups": groups}):
        gram = linear_decoding(x, y, **kw)
        ref = linear_decoding(x, y, solver="sklearn", **kw)
        np.testing.assert_allclose(gram.fold_scores, ref.fold_scores, atol=1e-9)
    with pytest.raises(ValueError):
        linear_decoding(x, y, solver="qr")


def test_logistic_decoding_of_a_separable_condition():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((600, 10))
    w = rng.standard_normal(10)
    keep = np.abs(x @ w) > 0.5  # a margin
    x, labels = x[keep], np.where(x[keep] @ w > 0, "cw", "ccw")
    s = logistic_decoding(x, labels)
    assert s.metric == "accuracy" and s.mean > 0.98
    assert logistic_decoding(x * 1000, labels, standardize=False).mean > 0.95
    assert np.isnan(logistic_decoding(x, np.full(len(x), "cw")).mean)


def _manual_fold_accuracy(x, labels, splitter, standardize):
    """Per-fold accuracy computed directly with sklearn, for comparison."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    out = []
    for train, test in splitter.split(x, labels):
        model = LogisticRegression(max_iter=10_000)
        model = make_pipeline(StandardScaler(), model) if standardize else model
        out.append(model.fit(x[train], labels[train]).score(x[test], labels[test]))
    return np.array(out)


def test_condition_decoding_uses_shuffled_stratified_folds_on_raw_inputs():
    """F8: StratifiedKFold(5, shuffle=True, random_state=42) on unscaled inputs by default;
    shuffle=False, standardize=True is the behaviour before."""
    from sklearn.model_selection import StratifiedKFold

    rng = np.random.default_rng(6)
    n = 200
    labels = np.repeat(["ccw", "cw"], n // 2)  # rows in order, as a dataset stores them
    drift = np.tile(np.linspace(-3, 3, n // 2), 2)  # the signal drifts along each class's rows
    sign = np.where(labels == "cw", 1.0, -1.0)
    x = np.column_stack([sign * (0.3 + drift**2) + rng.standard_normal(n), 50 * drift])
    new = logistic_decoding(x, labels)
    want = _manual_fold_accuracy(
        x, labels, StratifiedKFold(5, shuffle=True, random_state=42), False
    )
    np.testing.assert_allclose(new.per_fold, want)
    old = logistic_decoding(x, labels, shuffle=False, standardize=True)
    np.testing.assert_allclose(
        old.per_fold, _manual_fold_accuracy(x, labels, StratifiedKFold(5), True)
    )
    assert not np.allclose(new.per_fold, old.per_fold)  # the folds matter on drifting rows


def test_decoding_reads_the_action_clipped(write_dataset):
    """F8: the action layer as the reference recorded it (sb3 predict: clipped to [-1, 1])."""
    rng = np.random.default_rng(9)
    episodes = []
    for _ in range(10):
        action = 2.0 * rng.standard_normal((30, 2))
        steps = {"action": action, "qpos": np.clip(action[:, :1], -1, 1)}
        episodes.append((steps, {}))
    ds = write_dataset(episodes, float_dtype=None)
    clipped = decode_layers(ds, ["action"], class_target=None)
    assert clipped.scores["action"]["joint_position"].mean == pytest.approx(1.0, abs=1e-9)
    raw = decode_layers(ds, ["action"], class_target=None, clip_action=False)
    assert raw.scores["action"]["joint_position"].mean < 0.95


def make_layer_dataset(write_dataset, n_episodes=20, t=40):
    rng = np.random.default_rng(2)
    episodes = []
    for e in range(n_episodes):
        cond = "cw" if e % 2 else "ccw"
        mass = rng.uniform(0.05, 0.3)
        qpos = rng.standard_normal((t, 4))
        layer_1 = rng.standard_normal((t, 8))
        layer_1[:, 0] = 3.0 * mass - 1.0  # the mass is a linear function of the layer
        layer_1[:, 1] = (1.0 if cond == "cw" else -1.0) + 0.1 * rng.standard_normal(t)
        layer_1[:, 2:6] = qpos  # the joint state is copied into the layer
        steps = {"layer_1": layer_1, "layer_2": rng.standard_normal((t, 8)), "qpos": qpos}
        episodes.append((steps, {"condition": cond, "mass_1": mass, "size_1": rng.uniform()}))
    return write_dataset(episodes, float_dtype=None)


def test_decode_layers(write_dataset, tmp_path):
    ds = make_layer_dataset(write_dataset)
    table = decode_layers(ds, ["layer_1", "layer_2", "absent"])
    assert table.layers == ["layer_1", "layer_2"]
    assert table.targets == ["mass_1", "size_1", "joint_position", "condition"]
    l1, l2 = table.scores["layer_1"], table.scores["layer_2"]
    assert l1["mass_1"].mean == pytest.approx(1.0, abs=1e-9)
    assert l1["joint_position"].mean == pytest.approx(1.0, abs=1e-9)
    assert l1["joint_position"].per_output_mean.shape == (4,)
    assert l1["condition"].mean > 0.99
    assert l2["mass_1"].mean < 0.05
    assert l2["condition"].mean < 0.8
    # Per-step folds leak episode identity: layer_1's per-episode constants (mass, condition)
    # "explain" some of 20 random sizes. Holding out whole episodes removes that.
    assert 0.0 < l1["size_1"].mean < 0.3
    held_out = decode_layers(ds, ["layer_1"], group_by_episode=True)
    assert held_out.scores["layer_1"]["size_1"].mean < 0.0
    assert held_out.scores["layer_1"]["mass_1"].mean == pytest.approx(1.0, abs=1e-9)
    assert held_out.scores["layer_1"]["condition"].mean > 0.99
    rows = table.rows()
    assert {r["layer"] for r in rows} == {"layer_1", "layer_2"} and len(rows) == 8
    assert table.write_csv(tmp_path / "d.csv").read_text().startswith("layer,target,metric")
    data = json.loads(table.write_json(tmp_path / "d.json").read_text())
    assert data["layer_1"]["condition"]["metric"] == "accuracy"
    small = decode_layers(
        ds,
        ["layer_1"],
        episode_targets=["mass_1"],
        step_targets={},
        class_target=None,
        max_rows=300,
    )
    assert list(small.scores["layer_1"]) == ["mass_1"]
    assert small.scores["layer_1"]["mass_1"].mean == pytest.approx(1.0, abs=1e-9)


def test_direction_decoding(write_dataset, tmp_path):
    rng = np.random.default_rng(3)
    t = 50
    theta = 2 * np.pi * np.arange(t) / t
    scales = np.linspace(0.3, 0.01, 23)
    episodes = []
    for e in range(40):
        sign = 1.0 if e % 2 else -1.0
        qpos = scales * rng.standard_normal((t, 23))  # decreasing-variance noise dims
        qpos[:, 0] = 2 * np.cos(theta + 0.1 * rng.standard_normal())
        qpos[:, 1] = 2 * sign * np.sin(theta + 0.1 * rng.standard_normal())
        length = t - int(rng.integers(0, 5))  # variable lengths get zero-padded
        episodes.append(({"qpos": qpos[:length]}, {"condition": "cw" if sign > 0 else "ccw"}))
    ds = write_dataset(episodes, float_dtype=None)
    res = direction_decoding(ds)
    assert res.labels == ["PC 1-3", "PC 6-8", "PC 13-15", "PC 21-23"]
    assert res.n_episodes == 40 and res.chance == 0.5
    assert res.scores[0].mean > 0.95
    assert res.scores[0].fold_scores.shape == (5, 1)
    narrow = direction_decoding(ds, position=("qpos", slice(0, 10)))
    assert np.isfinite(narrow.scores[1].mean) and np.isnan(narrow.scores[2].mean)
    assert res.write_csv(tmp_path / "dir.csv").read_text().startswith("pcs,start,stop")
