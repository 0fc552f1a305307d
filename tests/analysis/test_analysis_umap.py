"""UMAP embeddings per layer (F9): rows, phase, episode budget, separation, and the skip line."""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest

from curriculum_rl.analysis.embedding import choose_episodes, phase_of
from curriculum_rl.analysis.report_sections import AnalysisError, run_umap


def two_condition_dataset(write_dataset, n_episodes: int = 8, t: int = 40):
    """cw and ccw episodes whose ``layer_1`` sits in two far-apart clusters, ``observation`` in
    one; a rotating target (period 2 s) starting at ``start_angle``."""
    rng = np.random.default_rng(0)
    episodes = []
    for e in range(n_episodes):
        cond = "cw" if e % 2 else "ccw"
        centre = 6.0 if cond == "cw" else -6.0
        steps = {
            "layer_1": centre + rng.standard_normal((t, 30)),
            "observation": rng.standard_normal((t, 5)),
            "action": 3.0 * rng.standard_normal((t, 4)),
        }
        fields = {"condition": cond, "start_angle": 0.5 * e, "period": 2.0}
        episodes.append((steps, fields))
    return write_dataset(episodes, float_dtype=None, attrs={"control_dt": 0.025})


def test_choose_episodes_keeps_whole_episodes_within_the_budget():
    lengths = np.array([40, 40, 40, 40, 10, 40])
    labels = np.array(["a", "b", "a", "b", "a", "b"])
    np.testing.assert_array_equal(choose_episodes(lengths, labels, None), [0, 1, 2, 3, 5])
    chosen = choose_episodes(lengths, labels, 60, seed=1)  # 26 rows per episode after step 13
    assert chosen.size == 2 and set(labels[chosen]) == {"a", "b"}  # one of each condition
    assert choose_episodes(lengths, labels, 5).size == 1  # at least one episode


def test_phase_is_the_target_angle_or_the_time(write_dataset):
    ds = two_condition_dataset(write_dataset, n_episodes=2, t=20)
    idx = np.array([0, 1])
    steps = np.tile(np.arange(20), 2)
    phase, label = phase_of(ds, idx, steps, np.array([20, 20]))
    assert label == "target angle (rad)"
    # episode 0: ccw (+), start 0; episode 1: cw (-), start 0.5; 2 pi / 2 s at 0.025 s a step
    want0 = np.mod(2 * math.pi * np.arange(20) * 0.025 / 2.0, 2 * math.pi)
    want1 = np.mod(0.5 - 2 * math.pi * np.arange(20) * 0.025 / 2.0, 2 * math.pi)
    np.testing.assert_allclose(phase, np.concatenate([want0, want1]), atol=1e-12)
    bare = write_dataset([({"layer_1": np.zeros((5, 2))}, {})], name="bare.h5")
    time_phase, time_label = phase_of(bare, np.array([0]), np.arange(5), np.array([5]))
    assert time_label == "time (s)" and time_phase[-1] == pytest.approx(4.0)


def test_umap_embeds_each_layer(write_dataset, tmp_path):
    pytest.importorskip("umap", reason="umap-learn is an optional analysis dependency")
    ds = two_condition_dataset(write_dataset)
    section = run_umap(ds, tmp_path / "umap")
    numbers = section.numbers
    assert numbers["rows"] == 8 * (40 - 14) and numbers["n_episodes"] == 8  # steps > 13
    assert numbers["conditions"] == ["ccw", "cw"] and numbers["phase"] == "target angle (rad)"
    layers = numbers["layers"]
    assert set(layers) == {"observation", "layer_1", "action"}
    assert layers["layer_1"]["n_pca"] == 25 and layers["observation"]["n_pca"] == 5
    assert layers["layer_1"]["silhouette"] > 0.5  # the two clusters stay apart in 3D
    assert layers["observation"]["silhouette"] < layers["layer_1"]["silhouette"]
    saved = np.load(tmp_path / "umap" / "umap.npz")
    assert saved["layer_1"].shape == (8 * 26, 3) and saved["step"].min() == 14
    assert json.loads((tmp_path / "umap" / "umap.json").read_text())["random_state"] == 42
    png = tmp_path / "umap" / "umap.png"
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size < 300_000
    capped = run_umap(ds, tmp_path / "capped", max_rows=60, layers=["layer_1"])
    assert capped.numbers["rows"] == 52 and capped.numbers["conditions"] == ["ccw", "cw"]


def test_without_umap_learn_the_analysis_is_skipped_with_the_hint(
    write_dataset, tmp_path, monkeypatch
):
    monkeypatch.setitem(sys.modules, "umap", None)  # makes `import umap` fail
    ds = two_condition_dataset(write_dataset, n_episodes=2)
    with pytest.raises(AnalysisError, match=r"umap-learn is not installed \(pip install"):
        run_umap(ds, tmp_path / "umap")
