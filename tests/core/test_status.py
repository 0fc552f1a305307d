"""Why has a run not advanced? The criterion's progress in the bar, the log and `status`."""

from __future__ import annotations

from curriculum_rl.cli import main
from curriculum_rl.curriculum.criteria import (
    AnyOf,
    FrameBudget,
    MetricThreshold,
    Never,
    Plateau,
    criterion_progress,
)
from curriculum_rl.train.run_dir import load_events
from curriculum_rl.train.trainer import train
from tests.helpers import TINY, compose, require_pointmass


def test_criteria_say_how_far_the_stage_is_from_promotion():
    threshold = MetricThreshold("eval/solved_fraction", 0.85, window=3, min_frames=1_000_000)
    for value in (0.6, 0.64):
        threshold.update({"eval/solved_fraction": value}, 400_000)
    either = AnyOf([threshold, FrameBudget(10_000_000)])
    assert criterion_progress(either, 3_100_000) == (
        "solved_fraction 0.62/0.85, window 2/3, min frames 3.1M/1M | budget 3.1M/10M"
    )
    plateau = Plateau("eval/return", patience=5)
    plateau.update({"eval/return": 1.0}, 0)
    plateau.update({"eval/return": 0.5}, 0)
    assert criterion_progress(plateau, 0) == "return best 1, 1/5 evals without improvement"
    assert "trains to the run's budget" in criterion_progress(Never(), 5_000)


def test_status_reports_stage_progress_latest_eval_and_timeline(tmp_path, capsys):
    require_pointmass()
    run = tmp_path / "run"
    train(compose(["task=pointmass", "curriculum=distance", *TINY, "total_frames=2400"]), run)
    evaluations = [e for e in load_events(run / "events.jsonl") if e["event"] == "evaluation"]
    assert evaluations and "solved_fraction" in evaluations[-1]["progress"]
    main(["status", str(run)])
    out = capsys.readouterr().out
    assert f"run {run}: task pointmass, curriculum distance (3 stages)" in out
    assert "promotion: solved_fraction" in out and "latest evaluation at 2,400 frames" in out
    assert "timeline:" in out and "distance_0.25" in out
