"""Active muscles vs threshold, and tangling Q, on signals with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from curriculum_rl.analysis.muscles import active_counts, active_muscles, active_muscles_curve
from curriculum_rl.analysis.tangling import (
    episode_tangling,
    layer_tangling,
    tangling_by_layer,
    trajectory_tangling,
    write_tangling,
)
from tests.analysis.synthetic import orthonormal


def test_active_muscle_counts():
    rng = np.random.default_rng(0)
    n_active = rng.integers(0, 11, size=500)
    x = np.zeros((500, 39))
    for row, n in zip(x, n_active, strict=True):
        row[rng.choice(39, size=n, replace=False)] = 0.5
    curve = active_muscles_curve(x, [0.0, 0.05, 0.49, 0.5, 0.9])
    np.testing.assert_allclose(curve.mean_active, [n_active.mean()] * 3 + [0.0, 0.0])
    assert curve.std_active[1] == pytest.approx(n_active.std())
    assert curve.at_report == pytest.approx(n_active.mean())  # at 5%
    np.testing.assert_array_equal(active_counts(x, 0.05), n_active)
    full = active_muscles_curve(rng.uniform(size=(100, 39)))
    assert full.thresholds.size == 101 and np.all(np.diff(full.mean_active) <= 0)
    assert full.mean_active[0] == 39 and full.mean_active[-1] == 0


def test_active_muscles_from_dataset(write_dataset, tmp_path):
    # excitation (ctrl): muscle 0 at 1%, three at 20%; activation state (muscle_act): all above
    ctrl = np.full((10, 4), 0.2)
    ctrl[:, 0] = 0.01
    act = np.full((10, 4), 0.06)
    steps = [
        ({"ctrl": ctrl, "muscle_act": act}, {}),
        ({"ctrl": ctrl[:3], "muscle_act": act[:3]}, {}),
    ]
    ds = write_dataset(steps)
    curve = active_muscles(ds)  # default: ctrl, the reference's muscle_act (env.last_ctrl)
    assert curve.at_report == 3.0 and curve.n_steps == 13 and curve.label == "synthetic"
    assert active_muscles(ds, "excitation").at_report == 3.0
    assert active_muscles(ds, "muscle_act").at_report == 4.0  # the default before
    assert active_muscles(ds, "activation").at_report == 4.0
    assert json.loads(curve.write_json(tmp_path / "m.json").read_text())["at_report"] == 3.0
    assert len(curve.write_csv(tmp_path / "m.csv").read_text().splitlines()) == 102


def circle(n: int = 200, radius: float = 1.0) -> np.ndarray:
    theta = 2 * np.pi * np.arange(n) / n
    return radius * np.stack([np.cos(theta), np.sin(theta)], axis=1)


def figure_eight(n: int = 200, radius: float = 1.0) -> np.ndarray:
    theta = 2 * np.pi * np.arange(n) / n  # lemniscate of Gerono, crossing itself at the origin
    return radius * np.stack([np.sin(theta), np.sin(theta) * np.cos(theta)], axis=1)


def test_circle_has_constant_known_tangling():
    n, f = 200, 40.0
    q = trajectory_tangling(circle(n), frequency=f)
    # central differences turn the circle into a rotated copy scaled by sin(w dt)/dt, so every
    # pair of interior points has the ratio (sin(w dt)/dt)^2 (w = angular step per second)
    w_dt = 2 * np.pi / n
    expected = (np.sin(w_dt) * f) ** 2
    # Every interior point pairs with other interior points at exactly that ratio, so it bounds
    # Q(t) from below; the one-sided derivatives at the two ends raise the max only slightly.
    assert q[1:-1].min() >= expected * (1 - 1e-9)
    np.testing.assert_allclose(np.median(q[1:-1]), expected, rtol=0.03)
    assert q.max() < 5 * expected
    # (and sin(w dt)/dt -> w: Q is the squared angular speed, (2 pi f / n)^2)
    assert expected == pytest.approx((2 * np.pi * f / n) ** 2, rel=1e-3)


def test_circle_less_tangled_than_figure_eight():
    for n in (100, 200, 201):
        assert episode_tangling(circle(n)) < episode_tangling(figure_eight(n))
    assert episode_tangling(figure_eight(200)) > 100 * episode_tangling(circle(200))


def test_tangling_blocking_and_edge_cases():
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.standard_normal((150, 5)), axis=0)
    np.testing.assert_allclose(
        trajectory_tangling(x, block_elems=100), trajectory_tangling(x), rtol=1e-12
    )
    assert trajectory_tangling(np.zeros((1, 3))).shape == (1,)
    still = trajectory_tangling(np.zeros((10, 3)))
    assert np.all(np.isfinite(still)) and np.all(still == 0)
    assert trajectory_tangling(np.arange(10.0)).shape == (10,)  # 1-D input is one dimension


def test_layer_tangling_ranks_layers(write_dataset, tmp_path):
    rng = np.random.default_rng(2)
    embed = orthonormal(rng, 2, 20)
    episodes = []
    for e in range(6):
        r = 1.0 + 0.1 * e
        steps = {
            "lstm_c": circle(200, r) @ embed + 1e-3 * rng.standard_normal((200, 20)),
            "action": figure_eight(200, r) @ embed + 1e-3 * rng.standard_normal((200, 20)),
            "observation": rng.standard_normal((200, 3)),
        }
        episodes.append((steps, {"condition": e % 2}))
    ds = write_dataset(episodes, float_dtype=None)
    res = tangling_by_layer(ds, ["lstm_c", "action", "observation", "missing"])
    assert list(res) == ["lstm_c", "action", "observation"]
    memory, action = res["lstm_c"], res["action"]
    assert memory.per_episode.shape == (6,)
    assert np.all(memory.per_episode < action.per_episode)
    assert memory.n_components == 8 and res["observation"].n_components == 3
    assert memory.explained_variance > 0.99
    assert memory.mean == pytest.approx(memory.pooled_mean)  # equal lengths: Eq. 4 = mean of means
    sub = layer_tangling(ds, "lstm_c", episodes=[1, 3], n_components=2)
    np.testing.assert_array_equal(sub.episodes, [1, 3])
    assert sub.n_components == 2
    data = json.loads(write_tangling(res, tmp_path / "t.json").read_text())
    assert len(data["lstm_c"]["per_episode"]) == 6
    assert write_tangling(res, tmp_path / "t.csv").read_text().startswith("layer,mean")
    lines = write_tangling(res, tmp_path / "e.csv", per_episode=True).read_text().splitlines()
    assert lines[0] == "episode,lstm_c,action,observation" and len(lines) == 7


def test_action_layer_tangling_reads_the_clipped_action(write_dataset):
    """The action as the reference recorded it (sb3 predict: clipped to [-1, 1])."""
    t = np.arange(100) * 0.025
    action = np.stack([2.0 * np.sin(2 * np.pi * t), 1.5 * np.cos(2 * np.pi * t)], axis=1)
    ds = write_dataset([({"action": action}, {})], float_dtype=None)
    clipped = layer_tangling(ds, "action").per_episode[0]
    assert clipped == pytest.approx(episode_tangling(np.clip(action, -1, 1)), rel=1e-9)
    raw = layer_tangling(ds, "action", clip_action=False).per_episode[0]
    assert raw == pytest.approx(episode_tangling(action), rel=1e-9)
    assert raw != pytest.approx(clipped, rel=1e-3)
