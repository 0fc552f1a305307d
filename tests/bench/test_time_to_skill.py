"""bench/time_to_skill.py: first batch at the level, frames and wall-clock, relative to the
first run."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, REPO / "bench" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _run(path: Path, fps: float, lengths: list[float], episodes: int = 100) -> Path:
    """A run whose batches of 1,000 frames each finish ``episodes`` episodes of these lengths."""
    path.mkdir()
    rows = ["frames,wall_time_s,metric,value"]
    for k, length in enumerate(lengths, start=1):
        f = 1000 * k
        rows += [f"{f},{f / fps},train/episodes,{episodes}"]
        rows += [f"{f},{f / fps},train/episode_length,{length}"]
    (path / "metrics.csv").write_text("\n".join(rows) + "\n")
    return path


def test_time_to_skill_reports_frames_and_wall_clock_relative_to_the_first(tmp_path, capsys):
    bench = _load("time_to_skill")
    slow = _run(tmp_path / "slow", fps=100.0, lengths=[20, 50, 80, 110, 120])
    fast = _run(tmp_path / "fast", fps=500.0, lengths=[20, 40, 60, 90, 105, 130])
    never = _run(tmp_path / "never", fps=100.0, lengths=[20, 30])
    bench.main(
        [
            str(slow),
            str(fast),
            str(never),
            "--labels",
            "slow",
            "fast",
            "never",
            "--out",
            str(tmp_path / "fig.png"),
        ]
    )
    out = capsys.readouterr().out
    # slow first reaches 100 in its 4th batch (4,000 frames, 40 s), fast in its 5th (5,000, 10 s)
    assert (
        "| slow | 100 | batch at 4,000 | 4k | 0.7 min | 1.00x the time, 1.00x the frames |" in out
    )
    assert (
        "| fast | 500 | batch at 5,000 | 5k | 0.2 min | 0.25x the time, 1.25x the frames |" in out
    )
    assert "| never | 100 | not reached by 2,000 frames" in out
    assert (tmp_path / "fig.png").stat().st_size > 10_000


def test_the_curve_averages_the_last_100_episodes_across_batches(tmp_path):
    bench = _load("time_to_skill")
    # 50 episodes a batch: each point is the mean of the last two batches
    run = _run(tmp_path / "r", fps=100.0, lengths=[10, 30, 50], episodes=50)
    frames, seconds, curve = bench.training_curve(run, "train/episode_length")
    assert list(frames) == [1000, 2000, 3000] and list(seconds) == [10, 20, 30]
    assert list(curve) == [10, 20, 40]


def test_without_a_first_run_reaching_the_level_no_ratio_is_made_up(tmp_path, capsys):
    bench = _load("time_to_skill")
    never = _run(tmp_path / "never", fps=100.0, lengths=[20, 30])
    fast = _run(tmp_path / "fast", fps=500.0, lengths=[20, 105])
    bench.main([str(never), str(fast), "--out", str(tmp_path / "fig.png")])
    assert "| fast | 500 | batch at 2,000 | 2k | 0.1 min | the first run did not reach it |" in (
        capsys.readouterr().out
    )
