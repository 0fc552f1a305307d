"""The ablation bench evaluates a grid's runs on one final task with one evaluator."""

from __future__ import annotations

import csv
import importlib.util
import sys
from pathlib import Path

import pytest

from curriculum_rl.train.trainer import train
from tests.helpers import TINY, compose, require_pointmass

BENCH = Path(__file__).resolve().parents[2] / "bench" / "ablation.py"


def _load_bench():
    spec = importlib.util.spec_from_file_location("ablation", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["ablation"] = module  # its dataclass resolves annotations through it
    spec.loader.exec_module(module)
    return module


def _train(root: Path, curriculum: str, seed: int, *extra: str) -> Path:
    run_dir = root / f"{curriculum}_{seed}"
    cfg = compose(
        ["task=pointmass", f"curriculum={curriculum}", f"seed={seed}", *TINY, "total_frames=1600"]
        + list(extra)
    )
    train(cfg, run_dir)
    return run_dir


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    require_pointmass()
    root = tmp_path_factory.mktemp("sweep")
    for curriculum in ("none", "distance"):
        for seed in (0, 1):
            _train(root, curriculum, seed)
    return root


def test_every_run_is_scored_on_the_same_final_task(grid, tmp_path, capsys):
    bench = _load_bench()
    out = tmp_path / "ablation_pointmass.png"
    bench.main([str(grid), "--out", str(out), "--episodes", "16", "--order", "none,distance"])
    assert out.stat().st_size > 5_000
    with out.with_suffix(".csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["curriculum"], r["seed"]) for r in rows) == [
        ("distance", "0"),
        ("distance", "1"),
        ("none", "0"),
        ("none", "1"),
    ]
    assert {r["frames"] for r in rows} == {"1600"}
    assert all(0.0 <= float(r["final_solved_fraction"]) <= 1.0 for r in rows)
    # One evaluator: scoring a run again, alone, gives the same number.
    again = bench.evaluate_grid([Path(rows[0]["run"])], 16, bench.DEFAULT_SEED, 10)[3][0]
    assert again.metric == pytest.approx(float(rows[0]["final_solved_fraction"]))
    printed = capsys.readouterr().out
    assert "none: mean" in printed and "distance: mean" in printed


def test_another_episode_statistic_can_score_the_grid(grid, tmp_path):
    bench = _load_bench()
    out = tmp_path / "by_return.png"
    bench.main([str(grid), "--out", str(out), "--episodes", "8", "--metric", "episode_return"])
    with out.with_suffix(".csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and all("final_episode_return" in r for r in rows)
    with pytest.raises(SystemExit, match="no metric 'pose_err'.*episode_return"):
        bench.main([str(grid), "--out", str(out), "--episodes", "8", "--metric", "pose_err"])


def test_runs_on_another_final_task_are_refused(grid, tmp_path):
    bench = _load_bench()
    other = _train(tmp_path, "none", 0, "task.env.episode_steps=30")
    with pytest.raises(SystemExit, match="another final task, env config or task"):
        bench.main([str(grid / "none_0"), str(other), "--out", str(tmp_path / "x.png")])


def test_the_final_task_curve_joins_final_task_evals_of_earlier_stages_and_last_stage_evals(
    grid, tmp_path
):
    from curriculum_rl.train.run_dir import read_metrics

    bench = _load_bench()
    run = _train(tmp_path, "distance", 0, "eval.final_task=true")
    curve = bench.final_task_curve(run, "solved_fraction", last_stage=2)
    # stage 0 throughout its 1600 frames: every point is an eval/final/ one
    assert curve == sorted(read_metrics(run / "metrics.csv")["eval/final/solved_fraction"])
    assert len(curve) == 2  # evaluations at 800 and 1600 frames
    none = bench.final_task_curve(grid / "none_0", "solved_fraction", last_stage=0)
    assert none == sorted(read_metrics(grid / "none_0" / "metrics.csv")["eval/solved_fraction"])
    assert len(none) == 2


def test_the_eval_that_promotes_into_the_last_stage_is_not_a_final_task_point(tmp_path):
    # The eval that promotes stage 1 ran on stage 1 but is logged at stage 2's first frame
    # (1600), beside curriculum/stage = 2: the curve must not take it for a final-task point.
    bench = _load_bench()
    run = tmp_path / "run"
    run.mkdir()
    rows = [
        (800, "eval/solved_fraction", 0.9),
        (800, "curriculum/stage", 1),
        (1600, "eval/solved_fraction", 0.8),  # the promoting eval, on stage 1
        (1600, "curriculum/stage", 2),
        (2400, "eval/solved_fraction", 0.3),
        (2400, "curriculum/stage", 2),
    ]
    (run / "metrics.csv").write_text(
        "frames,wall_time_s,metric,value\n"
        + "".join(f"{f},{f / 100},{k},{v}\n" for f, k, v in rows)
    )
    (run / "timeline.csv").write_text(
        "index,name,start_frame,end_frame,reason,metric,value,handoff,handoff_frame,handoff_value\n"
        "0,a,0,800,,,,,,\n1,b,800,1600,,,,,,\n2,c,1600,,,,,,,\n"
    )
    assert bench.final_task_curve(run, "solved_fraction", last_stage=2) == [(2400, 0.3)]
    # A run that never entered the last stage has no final-task point without eval/final/.
    assert bench.final_task_curve(run, "solved_fraction", last_stage=3) == []


def test_reach_lists_the_first_frame_of_each_run_at_the_level(grid, tmp_path):
    bench = _load_bench()
    assert bench.first_reached([(800, 0.1), (1600, 0.5), (2400, 0.9)], 0.5) == 1600
    assert bench.first_reached([(800, 0.1)], 0.5) is None
    out = tmp_path / "a.png"
    bench.main([str(grid), "--out", str(out), "--episodes", "8", "--reach", "0.0"])
    with out.with_suffix(".csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    # every curve is >= 0 at its first evaluation (800 frames), except runs without one
    column = "final_task_solved_fraction_0_frame"
    assert {r[column] for r in rows if r["curriculum"] == "none"} == {"800"}


def test_split_by_labels_the_runs_that_differ_from_most_on_a_config_key(grid, tmp_path):
    """Two variants of one curriculum in one figure: runs that ran with another hand-off than
    most of the grid get their own label (and bar), the others keep the curriculum's name."""
    bench = _load_bench()
    _train(tmp_path, "distance", 0, "curriculum.handoff=current")
    out = tmp_path / "split.png"
    bench.main(
        [
            str(grid),
            str(tmp_path / "distance_0"),
            "--out",
            str(out),
            "--episodes",
            "4",
            "--split-by",
            "curriculum.handoff",
            "--order",
            "none,distance,distance/handoff=current",
        ]
    )
    with out.with_suffix(".csv").open(newline="") as f:
        labels = sorted(r["curriculum"] for r in csv.DictReader(f))
    assert labels == ["distance", "distance", "distance/handoff=current", "none", "none"]
    assert bench.split_labels(["a", "b"], [{"k.x": 1}, {"k.x": 1}], ["k.x"]) == ["a", "b"]
