"""Every figure renders from real analysis results and saves a PNG."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from curriculum_rl.analysis import figures
from curriculum_rl.analysis.csi import csi_sweep
from curriculum_rl.analysis.decoding import decode_layers
from curriculum_rl.analysis.direction import direction_decoding
from curriculum_rl.analysis.muscles import active_muscles_curve
from curriculum_rl.analysis.synergies import fit_pca, synergy_table
from curriculum_rl.analysis.tangling import tangling_by_layer

PNG = b"\x89PNG"


def small_dataset(write_dataset):
    rng = np.random.default_rng(0)
    episodes = []
    for e in range(10):
        t = 30
        steps = {
            "qpos": rng.standard_normal((t, 23)),
            "qvel": rng.standard_normal((t, 23)),
            "muscle_act": rng.uniform(size=(t, 6)),
            "action": rng.standard_normal((t, 6)),
            "observation": np.cumsum(rng.standard_normal((t, 5)), axis=0),
            "lstm_c": np.cumsum(rng.standard_normal((t, 9)), axis=0),
        }
        episodes.append((steps, {"condition": "cw" if e % 2 else "ccw", "mass_1": rng.uniform()}))
    return write_dataset(episodes)


def check(fig, path):
    assert isinstance(fig, Figure)
    assert path.read_bytes()[:4] == PNG


def test_all_figures(write_dataset, tmp_path):
    ds = small_dataset(write_dataset)
    table = synergy_table(ds)
    pca = fit_pca(ds.field("action"))

    p = tmp_path / "fig3.png"
    check(figures.plot_cumulative_variance({"baoding": pca, "raw": np.full(4, 0.25)}, path=p), p)
    p = tmp_path / "table3.png"
    check(figures.plot_synergy_table(table, max_components=15, path=p), p)

    def evaluate(project):
        return np.clip(
            1 - np.abs(project(ds.field("action")) - ds.field("action")).mean(), 0, 1
        ) * np.ones(3)

    curves = [csi_sweep(pca, evaluate), csi_sweep(pca, evaluate, order="worst_to_best")]
    p = tmp_path / "sub" / "fig4b.png"
    check(figures.plot_csi(curves, markers={"95% EV": 4}, path=p), p)
    p = tmp_path / "fig4c.png"
    curve = active_muscles_curve(ds.field("muscle_act"), label="baoding")
    check(figures.plot_active_muscles([curve], path=p), p)
    p = tmp_path / "fig4d.png"
    check(figures.plot_direction_decoding(direction_decoding(ds), path=p), p)
    p = tmp_path / "fig6b.png"
    tang = tangling_by_layer(ds)
    check(figures.plot_tangling(tang, path=p), p)
    dec = decode_layers(ds, ["observation", "lstm_c"])
    for kind in ("bars", "heatmap"):
        p = tmp_path / f"fig6c_{kind}.png"
        check(figures.plot_decoding(dec, kind=kind, path=p), p)
    assert isinstance(figures.plot_csi({"x": curves[0]}), Figure)  # no path: nothing saved
