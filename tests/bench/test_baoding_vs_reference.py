"""The stage-01 comparison with the reference's own curve, on the run logs kept in the repo:
the README's figures stay what the logs say."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
BENCH = REPO / "bench" / "baoding_vs_reference.py"
LOGS = REPO / "curriculum_rl_tasks" / "baoding" / "docs" / "logs" / "stage01_scratch"


def _load_bench():
    spec = importlib.util.spec_from_file_location("baoding_vs_reference", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["baoding_vs_reference"] = module
    spec.loader.exec_module(module)
    return module


def _eval_run(bench, tmp_path: Path, curve: str, stages: str, evals) -> Path:  # noqa: ANN001
    """A run directory with ``stages`` as its timeline rows and ``evals`` as (frames, eval
    solved fraction); skips where the reference's ``curve`` is not beside the checkout."""
    if not (bench.CURVES / curve).exists():
        pytest.skip(
            f"the reference's curves are not at {bench.CURVES} (../shared beside the checkout)"
        )
    run = tmp_path / "run"
    run.mkdir()
    (run / "timeline.csv").write_text(
        "index,name,start_frame,end_frame,reason,metric,value,handoff,handoff_frame,handoff_value\n"
        + stages
    )
    rows = ["frames,wall_time_s,metric,value"]
    rows += [f"{f},1.0,eval/solved_fraction,{v}" for f, v in evals]
    (run / "metrics.csv").write_text("\n".join(rows) + "\n")
    return run


def test_the_window_mean_is_cut_at_the_run_end_on_both_curves():
    bench = _load_bench()
    frames = np.array([0.0, 100.0, 200.0])
    values = np.array([0.0, 1.0, 2.0])
    assert bench.window_mean(frames, values, 100.0, 0.1) == pytest.approx(1.0)
    assert bench.window_mean(frames, values, 200.0, 0.1, upto=200.0) == pytest.approx(1.9)
    assert np.isnan(bench.window_mean(frames, values, 200.0, 0.1))  # the curve ends at 200


def test_stage01_logs_meet_the_issue_milestones(tmp_path, capsys):
    bench = _load_bench()
    if not (bench.CURVES / "01_rsi_static_tb_rollout.csv").exists():
        pytest.skip(
            f"the reference's curves are not at {bench.CURVES} (../shared beside the checkout)"
        )
    bench.main(["stage01", str(LOGS), "--out", str(tmp_path / "fig.png")])
    out = capsys.readouterr().out
    assert "at 0.8M frames: 0.82 x the reference (0.93 over +-10%), meets >= 0.8" in out
    assert "at 1.6M frames: 0.99 x the reference (0.85 over +-10%), meets >= 0.8" in out
    assert (tmp_path / "fig.png").stat().st_size > 20_000


def test_best_span_mean_takes_every_window_of_the_span():
    bench = _load_bench()
    frames = np.array([0.0, 10.0, 20.0, 30.0])
    values = np.array([1.0, 3.0, 5.0, 0.0])
    assert bench.best_span_mean(frames, values, 20.0) == 4.0  # 3 and 5
    assert bench.best_span_mean(frames, values, 5.0) == 5.0


def test_stage02_compares_the_stage_s_evals_from_its_start(tmp_path, capsys):
    bench = _load_bench()
    run = _eval_run(
        bench,
        tmp_path,
        "02_rsi_period_30_tb_eval_score.csv",
        "0,01_hold,0,100000,,,,,,\n1,02_speed_30_rp,100000,,,,,,,\n",
        ((50000, 0.1), (150000, 0.5), (300000, 0.7)),
    )
    bench.main(["stage02", str(run), "--out", str(tmp_path / "fig.png")])
    out = capsys.readouterr().out
    # stage 02 starts at 100k: its evals are at 50k (0.5) and 200k (0.7) frames into it
    assert "| 50k | 0.500 (50k) |" in out and "| 200k | 0.700 (200k) |" in out
    assert "| 0.600 | " in out  # the mean of the stage's evals up to 200k
    # no config.yaml beside the logs: the promotion window spans 3 x 51,200 frames
    assert "best mean over 154k frames (the span of our promotion window: 3 evals)" in out
    assert "Ours: best mean of 3 consecutive evals n/a (2 evals)" in out  # 150k and 300k
    assert (tmp_path / "fig.png").exists()


def test_stages_reads_boundaries_thresholds_and_window_means_from_the_run(tmp_path, capsys):
    bench = _load_bench()
    run = _eval_run(
        bench,
        tmp_path,
        "03_rsi_period_25_tb_eval_score.csv",
        "1,02_speed_30_rp,0,300000,threshold,eval/solved_fraction,0.6,best,300000,0.7\n"
        "2,03_speed_25_rp,300000,,,,,,,\n",
        ((100000, 0.5), (200000, 0.6), (300000, 0.7), (400000, 0.4)),
    )
    progress = (
        (100000, 1, "solved_fraction 0.5/0.55, window 1/3"),
        (200000, 1, "solved_fraction 0.55/0.55, window 2/3"),
        (300000, 2, "solved_fraction -/0.6, window 0/3"),  # logged after the promotion
        (400000, 2, "solved_fraction 0.4/0.6, window 1/3"),
    )
    events = [
        {"event": "evaluation", "frames": f, "stage": s, "progress": p} for f, s, p in progress
    ]
    events.insert(2, {"event": "stage_end", "frames": 300000, "stage": 1, "value": 0.6})
    (run / "events.jsonl").write_text("\n".join(json.dumps(e) for e in events) + "\n")
    got = bench.criterion_progress(run)
    assert got["stage"].tolist() == [1, 1, 1, 2, 2]
    assert got["threshold"].tolist() == [0.55, 0.55, 0.55, 0.6, 0.6]
    # only full windows are the criterion's mean; the promoting one is the stage end's value
    assert np.isnan(got["window_mean"][[0, 1, 3, 4]]).all() and got["window_mean"][2] == 0.6
    bench.main(["stages", str(run), "--out", str(tmp_path / "fig.png")])
    out = capsys.readouterr().out
    assert (
        "| 02_speed_30_rp | 0 | 300,000 | threshold | eval/solved_fraction | 0.600 | best |" in out
    )
    assert "| 03_speed_25_rp | 300,000 | (running) |" in out
    # stage 02: evals at 100k-300k (mean 0.6), threshold 0.55; stage 03: one eval, 0.6
    assert "| 02_speed_30_rp | 300,000 | 3 | 0.500, 0.600 | 0.55 |" in out
    assert "| 03_speed_25_rp | 100,000 | 1 | 0.400, 0.400 | 0.60 |" in out
    assert (tmp_path / "fig.png").stat().st_size > 20_000
