"""The ablation claim, kept checked: on the cheapest task a curriculum beats none at equal frames.

A short version of the paper's Figure 1G grid, run the way users run one: a Hydra multirun of
``curriculum=none,distance`` over 3 seeds on the point mass with the sparse reward
(``distance_weight=0``: only steps inside the target radius pay, so the far target is found by
chance only rarely), scored by ``bench/ablation.py`` (every run's latest checkpoint on the
final task, one evaluator). The curriculum must promote through its stages and beat ``none``
on the final task, seed for seed.
"""

from __future__ import annotations

import csv
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers import require_pointmass

REPO = Path(__file__).resolve().parents[2]
FRAMES = 80_000
SEEDS = (0, 1, 2)


@pytest.mark.slow
def test_the_distance_curriculum_beats_none_on_the_sparse_final_task(tmp_path):
    require_pointmass()
    start = time.time()
    sweep = tmp_path / "sweep"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "curriculum_rl.cli",
            "-m",
            "task=pointmass",
            "curriculum=none,distance",
            "curriculum.params.distance_weight=0",
            f"seed={','.join(map(str, SEEDS))}",
            f"total_frames={FRAMES}",
            "logger.progress=false",
            f"hydra.sweep.dir={sweep}",
        ],
        check=True,
        cwd=tmp_path,
        capture_output=True,
        timeout=1200,
    )
    out = tmp_path / "ablation_pointmass.png"
    subprocess.run(
        [
            sys.executable,
            str(REPO / "bench" / "ablation.py"),
            str(sweep),
            "--order",
            "none,distance",
            "--episodes",
            "100",
            "--out",
            str(out),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    minutes = (time.time() - start) / 60
    with out.with_suffix(".csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    score = {(r["curriculum"], int(r["seed"])): float(r["final_solved_fraction"]) for r in rows}
    assert sorted(score) == sorted((c, s) for c in ("none", "distance") for s in SEEDS)
    assert {int(r["frames"]) for r in rows} == {FRAMES}, "equal frame budgets"
    curriculum_runs = [r for r in rows if r["curriculum"] == "distance"]
    # It promoted through all three stages, and early enough to train on the final task.
    assert all(int(r["stages_entered"]) == 3 for r in curriculum_runs), curriculum_runs
    assert all(int(r["first_promotion_frame"]) <= FRAMES // 2 for r in curriculum_runs)
    none = [score["none", s] for s in SEEDS]
    distance = [score["distance", s] for s in SEEDS]
    assert min(distance) > max(none), (distance, none)
    assert sum(distance) / 3 - sum(none) / 3 >= 0.3, (distance, none)
    assert minutes < 10, f"took {minutes:.1f} min"
    print(f"final-task solved fraction: distance {distance}, none {none}; {minutes:.1f} min")
