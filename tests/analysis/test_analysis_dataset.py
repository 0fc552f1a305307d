"""The rollout HDF5 format: round trip, selections, schema checks, resuming, streaming."""

from __future__ import annotations

import gc
import subprocess
import sys
import tracemalloc
import weakref

import h5py
import numpy as np
import pytest

from curriculum_rl.analysis.dataset import (
    RolloutDataset,
    RolloutWriter,
    decode_key,
    encode_key,
    write_csv,
    write_json,
)


def make_episodes(n: int = 7, seed: int = 0) -> list[tuple[dict, dict]]:
    rng = np.random.default_rng(seed)
    episodes = []
    for e in range(n):
        t = int(rng.integers(3, 21))
        steps = {
            "observation": rng.standard_normal((t, 5)),  # float64 in, float32 stored
            "qpos": rng.standard_normal((t, 3)).astype(np.float32),
            "reward": rng.standard_normal(t).astype(np.float32),
            "reward/solved": rng.random(t) > 0.5,
            "step": np.arange(t, dtype=np.int64),
            "lstm_state": rng.standard_normal((t, 2, 3)).astype(np.float32),
        }
        fields = {
            "condition": "cw" if e % 3 else "ccw",
            "mass_1": float(rng.uniform(0.1, 0.2)),
            "friction": rng.uniform(size=3),
            "episode_length": t,
        }
        episodes.append((steps, fields))
    return episodes


def expected(episodes, name, sel=None):
    sel = range(len(episodes)) if sel is None else sel
    dtype = np.float32 if episodes[0][0][name].dtype.kind == "f" else None
    return np.concatenate([np.asarray(episodes[i][0][name], dtype=dtype) for i in sel])


def test_round_trip(write_dataset):
    episodes = make_episodes()
    ds = write_dataset(episodes, attrs={"note": "x", "sizes": [1, 2]}, checkpoint="ckpt.pt")
    assert ds.n_episodes == 7
    lengths = [len(s["step"]) for s, _ in episodes]
    np.testing.assert_array_equal(ds.episode_lengths, lengths)
    np.testing.assert_array_equal(ds.episode_starts, np.cumsum([0, *lengths[:-1]]))
    assert ds.n_steps == sum(lengths)
    assert set(ds.step_fields) == set(episodes[0][0])
    assert set(ds.episode_fields) == set(episodes[0][1])
    for name in episodes[0][0]:
        got = ds.field(name)
        want = expected(episodes, name)
        assert got.dtype == want.dtype
        np.testing.assert_array_equal(got, want)
    assert ds.shape("lstm_state") == (2, 3)
    attrs = ds.attrs
    assert attrs["task"] == "synthetic" and attrs["seed"] == 1 and attrs["checkpoint"] == "ckpt.pt"
    assert attrs["note"] == "x" and attrs["sizes"] == [1, 2]
    assert attrs["format_version"] == 1 and attrs["created_at"]


def test_episode_access_and_selection(write_dataset):
    episodes = make_episodes()
    ds = write_dataset(episodes)
    for i, part in enumerate(ds.split("qpos")):
        np.testing.assert_array_equal(part, episodes[i][0]["qpos"])
    one = ds.episode(4)
    np.testing.assert_array_equal(one["reward/solved"], episodes[4][0]["reward/solved"])
    assert one["condition"] == episodes[4][1]["condition"]
    assert one["mass_1"] == episodes[4][1]["mass_1"]

    cw = [i for i, (_, f) in enumerate(episodes) if f["condition"] == "cw"]
    np.testing.assert_array_equal(ds.select(condition="cw"), cw)
    np.testing.assert_array_equal(ds.groups("condition")["cw"], cw)
    np.testing.assert_array_equal(ds.select(condition=["cw", "ccw"]), np.arange(7))
    heavy = [i for i, (_, f) in enumerate(episodes) if f["mass_1"] > 0.15]
    np.testing.assert_array_equal(ds.select(mass_1=lambda m: m > 0.15), heavy)
    np.testing.assert_array_equal(
        ds.select(predicate=lambda t: t["length"] > 10),
        [i for i, (s, _) in enumerate(episodes) if len(s["step"]) > 10],
    )
    # selections: unsorted indices, runs, masks, columns
    for sel in ([5, 1, 2], [0, 1, 2, 6], [3], cw):
        np.testing.assert_array_equal(
            ds.field("observation", sel), expected(episodes, "observation", sel)
        )
    mask = np.zeros(7, bool)
    mask[[2, 3]] = True
    np.testing.assert_array_equal(ds.field("qpos", mask), expected(episodes, "qpos", [2, 3]))
    np.testing.assert_array_equal(
        ds.field("qpos", [1], columns=slice(0, 2)), episodes[1][0]["qpos"][:, :2]
    )
    assert ds.field("qpos", []).shape == (0, 3)
    # per-row helpers
    np.testing.assert_array_equal(
        ds.row_episode([2, 0]), np.repeat([2, 0], ds.episode_lengths[[2, 0]])
    )
    np.testing.assert_array_equal(ds.row_step([3]), np.arange(ds.episode_lengths[3]))
    np.testing.assert_array_equal(
        ds.broadcast("mass_1", [1, 3]),
        np.repeat([episodes[1][1]["mass_1"], episodes[3][1]["mass_1"]], ds.episode_lengths[[1, 3]]),
    )
    np.testing.assert_array_equal(ds.select(friction=episodes[2][1]["friction"]), [2])
    table = ds.episode_table()
    np.testing.assert_array_equal(table["friction"], [f["friction"] for _, f in episodes])
    assert list(table["condition"]) == [f["condition"] for _, f in episodes]
    batches = list(ds.iter_episodes(["reward"], [6, 0]))
    np.testing.assert_array_equal(batches[0]["reward"], episodes[6][0]["reward"])


def test_keeps_float64_when_asked(write_dataset):
    x = np.random.default_rng(1).standard_normal((4, 2))
    ds = write_dataset([({"x": x}, {})], float_dtype=None)
    assert ds.field("x").dtype == np.float64
    np.testing.assert_array_equal(ds.field("x"), x)


def test_declared_schema_and_checks(tmp_path):
    path = tmp_path / "s.h5"
    with RolloutWriter(
        path,
        step_schema={"a": ((2,), np.float32), "n": ((), np.int64)},
        episode_schema={"condition": ((), str), "mass": ((), float)},
    ) as w:
        with pytest.raises(KeyError):
            w.append_episode({"a": np.zeros((3, 2))}, {"condition": "cw", "mass": 1.0})
        with pytest.raises(ValueError):
            w.append_episode(
                {"a": np.zeros((3, 3)), "n": np.zeros(3, int)}, {"condition": "cw", "mass": 1.0}
            )
        with pytest.raises(ValueError):
            w.append_episode(
                {"a": np.zeros((3, 2)), "n": np.zeros(4, int)}, {"condition": "cw", "mass": 1.0}
            )
        with pytest.raises(TypeError):
            w.append_episode(
                {"a": np.zeros((3, 2)), "n": np.zeros(3)}, {"condition": "cw", "mass": 1.0}
            )
        with pytest.raises(TypeError):
            w.append_episode(
                {"a": np.zeros((3, 2)), "n": np.zeros(3, int)}, {"condition": 1, "mass": 1.0}
            )
        w.append_episode({"a": np.ones((3, 2)), "n": np.arange(3)}, {"condition": "cw", "mass": 2})
    with RolloutDataset(path) as ds:
        assert ds.n_episodes == 1 and ds.field("a").dtype == np.float32
        assert ds.episode_field("mass")[0] == 2.0
    with pytest.raises(FileExistsError):
        RolloutWriter(path)


def test_append_resumes_and_trims_partial_rows(tmp_path):
    episodes = make_episodes(5)
    path = tmp_path / "r.h5"
    with RolloutWriter(path) as w:
        for steps, fields in episodes[:3]:
            w.append_episode(steps, fields)
    with h5py.File(path, "a") as f:  # an append cut off after its step rows, before its index
        ds = f["steps/qpos"]
        ds.resize(ds.shape[0] + 4, axis=0)
    with RolloutDataset(path) as ds:
        assert ds.n_episodes == 3
        np.testing.assert_array_equal(ds.field("qpos"), expected(episodes, "qpos", range(3)))
    with RolloutWriter(path, append=True) as w:
        assert w.n_episodes == 3
        for steps, fields in episodes[3:]:
            w.append_episode(steps, fields)
    with RolloutDataset(path) as ds:
        assert ds.n_episodes == 5
        for name in ("qpos", "reward/solved", "observation"):
            np.testing.assert_array_equal(ds.field(name), expected(episodes, name))


def test_key_encoding():
    for name in ("reward/solved", "a%2Fb", "plain", "x/y/z%"):
        assert decode_key(encode_key(name)) == name
        assert "/" not in encode_key(name)


def test_writer_holds_no_episode_data(tmp_path):
    """Streaming, structurally: appended arrays are not retained, memory does not grow with the
    number of episodes, and the rows are in the file after a flush."""
    rng = np.random.default_rng(0)
    t, d = 200, 256
    path = tmp_path / "stream.h5"
    with RolloutWriter(path, compression=None) as w:
        probe = rng.standard_normal((t, d)).astype(np.float32)
        ref = weakref.ref(probe)
        w.append_episode({"x": probe, "r": np.zeros(t)}, {"i": 0})
        del probe
        gc.collect()
        assert ref() is None, "the writer kept a reference to an appended array"

        episode_bytes = t * d * 4
        tracemalloc.start()
        for i in range(1, 80):  # ~16 MB appended in total
            w.append_episode(
                {"x": rng.standard_normal((t, d), dtype=np.float32), "r": np.zeros(t)}, {"i": i}
            )
            if i == 10:
                gc.collect()
                tracemalloc.reset_peak()
                base, _ = tracemalloc.get_traced_memory()
        gc.collect()
        current, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        # Python-side allocations stay within a few episodes (HDF5's own chunk cache is C memory,
        # bounded per dataset by the writer's cache size, not by the episode count).
        assert peak - base < 4 * episode_bytes
        assert current - base < episode_bytes / 2
        w.flush()
        assert path.stat().st_size >= 80 * episode_bytes
        assert w.n_episodes == 80


def test_result_writers(tmp_path):
    rows = [{"a": 1, "b": np.float64(0.5)}, {"a": 2, "c": float("nan")}]
    text = write_csv(tmp_path / "r.csv", rows).read_text().splitlines()
    assert text[0] == "a,b,c" and text[1] == "1,0.5,"
    import json

    data = json.loads(write_json(tmp_path / "r.json", {"x": np.arange(3), "y": np.nan}).read_text())
    assert data == {"x": [0, 1, 2], "y": None}


def test_package_import_is_light():
    code = (
        "import sys, curriculum_rl.analysis as a; "
        "heavy = [m for m in ('h5py', 'sklearn', 'matplotlib', 'torch') if m in sys.modules]; "
        "assert not heavy, heavy; assert a.RolloutDataset.__name__ == 'RolloutDataset'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_string_and_bool_step_fields(write_dataset):
    eps = [
        ({"label": np.array(["a", "bb", "c"]), "flag": np.array([True, False, e == 1])}, {})
        for e in range(3)
    ]
    ds = write_dataset(eps)
    np.testing.assert_array_equal(ds.field("label", [2, 0]), ["a", "bb", "c"] * 2)
    np.testing.assert_array_equal(ds.field("flag", [1]), [True, False, True])
    assert ds.field("flag").dtype == bool


def test_every_export_resolves():
    import curriculum_rl.analysis as analysis

    for name in analysis.__all__:
        assert getattr(analysis, name) is not None, name
    assert analysis.figures.plot_csi is not None
    with pytest.raises(AttributeError):
        analysis.no_such_name  # noqa: B018
