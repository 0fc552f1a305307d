"""Benchmark the rollout dataset format: write time, file size and read times.

Writes a synthetic recording shaped like a Baoding rollout (1,000 episodes x 200 steps by default,
~1,930 float32 per step: observation, joint states, actions, activations, rewards, LSTM states and
layer outputs) through :class:`~curriculum_rl.analysis.dataset.RolloutWriter`, once per compression
setting, then times reading it back with :class:`~curriculum_rl.analysis.dataset.RolloutDataset`.
The signals are smooth (a few sinusoids mixed into each field, squashed, plus noise) so compression
sees something like real activations rather than pure noise. Only ``append_episode`` is timed, not
the generation of the data. Reads are from the OS page cache (the file was just written).

Usage::

    python bench/dataset_io.py [--episodes 1000] [--steps 200] [--compression lzf gzip none]
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from curriculum_rl.analysis.dataset import RolloutDataset, RolloutWriter

STEP_FIELDS = {
    "observation": 203,  # 86 + muscle length/velocity/force
    "qpos": 37,
    "qvel": 35,
    "action": 39,
    "ctrl": 39,
    "muscle_act": 39,
    "lstm_h": 256,
    "lstm_c": 256,
    "lstm_out": 256,
    "layer_1": 256,
    "layer_2": 256,
    "value_features": 256,
}
REWARD_TERMS = ("pos_dist_1", "pos_dist_2", "solved", "alive")


def make_episode(rng: np.random.Generator, mixes: dict[str, np.ndarray], steps: int) -> tuple:
    t = np.arange(steps)[:, None] * 0.025
    freqs = rng.uniform(0.1, 1.0, size=8)
    latent = np.sin(2 * np.pi * freqs * t + rng.uniform(0, 2 * np.pi, size=8))
    fields = {
        name: np.tanh(latent @ mix + 0.05 * rng.standard_normal((steps, mix.shape[1]))).astype(
            np.float32
        )
        for name, mix in mixes.items()
    }
    fields["reward"] = rng.standard_normal(steps).astype(np.float32)
    for term in REWARD_TERMS:
        fields[f"reward/{term}"] = rng.standard_normal(steps).astype(np.float32)
    episode = {
        "condition": "cw" if rng.random() < 0.5 else "ccw",
        "mass_1": rng.uniform(0.14, 0.16),
        "mass_2": rng.uniform(0.14, 0.16),
        "size_1": rng.uniform(0.020, 0.022),
        "size_2": rng.uniform(0.020, 0.022),
        "period": 5.0,
        "episode_length": steps,
        "solved_fraction": rng.random(),
    }
    return fields, episode


def bench(path: Path, compression: str | None, episodes: int, steps: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    mixes = {n: rng.standard_normal((8, d)) / np.sqrt(8) for n, d in STEP_FIELDS.items()}
    floats_per_step = sum(STEP_FIELDS.values()) + 1 + len(REWARD_TERMS)
    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB
    write_s = 0.0
    with RolloutWriter(path, task="bench", compression=compression, overwrite=True) as writer:
        for _ in range(episodes):
            fields, episode = make_episode(rng, mixes, steps)
            start = time.perf_counter()
            writer.append_episode(fields, episode)
            write_s += time.perf_counter() - start
            del fields
        start = time.perf_counter()
    write_s += time.perf_counter() - start  # includes the final flush + close
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB

    ds = RolloutDataset(path)
    start = time.perf_counter()
    full = ds.field("lstm_c")
    read_full_s = time.perf_counter() - start
    cw = ds.select(condition="cw")
    start = time.perf_counter()
    half = ds.field("lstm_c", cw)
    read_sel_s = time.perf_counter() - start
    start = time.perf_counter()
    small = ds.field("qpos")
    read_small_s = time.perf_counter() - start
    start = time.perf_counter()
    n = sum(len(x) for x in ds.iter_episodes(["lstm_c"]))
    iter_s = time.perf_counter() - start
    assert full.shape == (episodes * steps, 256) and half.shape[0] == len(cw) * steps
    assert small.shape[1] == 37 and n == episodes
    ds.close()
    raw = episodes * steps * floats_per_step * 4
    return {
        "floats_per_step": floats_per_step,
        "raw_gb": raw / 1e9,
        "file_gb": path.stat().st_size / 1e9,
        "write_s": write_s,
        "write_mb_s": raw / 1e6 / write_s,
        "peak_rss_mb": peak_rss / 1e6,
        "base_rss_mb": base_rss / 1e6,
        "read_lstm_c_s": read_full_s,
        "read_lstm_c_cw_s": read_sel_s,
        "read_qpos_s": read_small_s,
        "iter_episodes_lstm_c_s": iter_s,
    }


def report(comp: str, episodes: int, steps: int, res: dict[str, float]) -> str:
    return (
        f"{comp:5s} {episodes} eps x {steps} steps x {res['floats_per_step']} float32 "
        f"({res['raw_gb']:.2f} GB raw): write {res['write_s']:.1f} s "
        f"({res['write_mb_s']:.0f} MB/s; "
        f"process peak RSS {res['peak_rss_mb']:.0f} MB, {res['base_rss_mb']:.0f} MB before), "
        f"file {res['file_gb']:.2f} GB; read lstm_c [{episodes * steps}x256] "
        f"{res['read_lstm_c_s']:.2f} s, its cw half {res['read_lstm_c_cw_s']:.2f} s, "
        f"qpos {res['read_qpos_s']:.2f} s, lstm_c episode by episode "
        f"{res['iter_episodes_lstm_c_s']:.2f} s"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--compression", nargs="+", default=["auto", "lzf", "gzip", "none"])
    parser.add_argument("--dir", type=Path, default=None, help="where to write (default: a tmpdir)")
    args = parser.parse_args()
    if len(args.compression) > 1:  # one fresh process per setting, so peak RSS is its own
        for comp in args.compression:
            cmd = [
                sys.executable,
                __file__,
                "--episodes",
                str(args.episodes),
                "--steps",
                str(args.steps),
                "--compression",
                comp,
            ]
            subprocess.run(cmd + (["--dir", str(args.dir)] if args.dir else []), check=True)
        return
    comp = args.compression[0]
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        path = Path(tmp) / f"bench_{comp}.h5"
        res = bench(path, None if comp == "none" else comp, args.episodes, args.steps)
    print(report(comp, args.episodes, args.steps, res), flush=True)


if __name__ == "__main__":
    main()
