"""Training and evaluating Baoding through the CLI: mean ± SEM overall and per condition, video."""

from __future__ import annotations

import ctypes.util
import json
import os
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "curriculum_rl.cli"]


def run(*args, env=None):
    out = subprocess.run([*CLI, *args], capture_output=True, text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("baoding") / "run"
    run(
        "task=baoding",
        f"run_dir={run_dir}",
        "total_frames=1024",
        "collector.num_envs=8",
        "algo.minibatch_size=256",
        "algo.epochs=1",
        "eval.every_frames=0",
        "logger.progress=false",
    )
    return run_dir


def test_eval_reports_overall_and_per_condition(checkpoint):
    out = run(
        "task=baoding",
        "mode=eval",
        f"evaluate.checkpoint={checkpoint}",
        "evaluate.on=P2",
        "evaluate.episodes=6",
        "evaluate.num_envs=3",
    )
    assert "baoding on P2: 6 episodes" in out and "solved_fraction" in out and "± " in out
    summary = json.loads((checkpoint / "eval" / "P2" / "summary.json").read_text())
    metrics = summary["metrics"]
    for key in ("solved_fraction", "solved_fraction_sem", "effort", "episode_length"):
        assert key in metrics
    counted = sum(metrics.get(f"{c}/episodes", 0) for c in ("hold", "cw", "ccw"))
    assert counted == 6
    rows = (checkpoint / "eval" / "P2" / "episodes.csv").read_text().strip().splitlines()
    assert len(rows) == 7 and rows[0].startswith("episode,episode_return")


@pytest.mark.skipif(
    ctypes.util.find_library("OSMesa") is None,
    reason="offscreen rendering needs libOSMesa (apt-get install libosmesa6)",
)
def test_eval_records_a_video_of_one_episode(checkpoint):
    """One frame per control step at the env's 40 Hz, renderers closed before exit."""
    env = {**os.environ, "MUJOCO_GL": "osmesa"}
    args = ["task=baoding", "mode=eval", f"evaluate.checkpoint={checkpoint}", "evaluate.on=P1"]
    args += ["evaluate.episodes=2", "evaluate.num_envs=2", "evaluate.video=true"]
    done = subprocess.run([*CLI, *args], capture_output=True, text=True, env=env, timeout=900)
    assert done.returncode == 0, done.stderr
    assert "Exception ignored" not in done.stderr, done.stderr
    lines = done.stdout.splitlines()
    video = [line.split(": ", 1)[1] for line in lines if line.startswith("video: ")]
    assert video and os.path.getsize(video[0]) > 10_000
    length = json.loads((checkpoint / "eval" / "P1" / "summary.json").read_text())
    assert video[0].endswith(".mp4"), video  # MP4 by default (imageio-ffmpeg is a dependency)
    import imageio.v2 as imageio

    reader = imageio.get_reader(video[0])
    assert reader.get_meta_data()["fps"] == 40  # one frame per 25 ms control step
    assert sum(1 for _ in reader) >= 10
    assert length["episodes"] == 2


def test_the_ablation_grid_runs_as_one_multirun(tmp_path):
    """Figure 1G's grid (every curriculum x seeds) through Hydra multirun, with a tiny budget."""
    sweep = tmp_path / "sweep"
    run(
        "-m",
        "task=baoding",
        "curriculum=none,location_only,speed_only,sds",
        "seed=0,1",
        "total_frames=256",
        "collector.num_envs=2",
        "collector.rollout_length=128",
        "algo.minibatch_size=128",
        "algo.epochs=1",
        "eval.every_frames=0",
        "task.env.physics_threads=1",
        "logger.progress=false",
        "logger.plot=false",
        f"hydra.sweep.dir={sweep}",
    )
    runs = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert len(runs) == 8
    first_stages = {}
    for r in runs:
        timeline = (r / "timeline.csv").read_text().splitlines()
        assert len(timeline) >= 2, r.name
        curriculum = r.name.split("curriculum=")[1].split(",")[0]
        first_stages.setdefault(curriculum, set()).add(timeline[1].split(",")[1])
    assert set(first_stages) == {"none", "location_only", "speed_only", "sds"}
    assert first_stages["sds"] == {"01_hold"}  # each job trained its own curriculum
    assert len({next(iter(v)) for v in first_stages.values()}) == 4
