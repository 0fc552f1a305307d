"""The learning check: the example task promotes through every stage and solves the last."""

from __future__ import annotations

import time

import pytest

from curriculum_rl.train.run_dir import read_metrics, read_timeline
from curriculum_rl.train.trainer import train
from tests.helpers import compose, require_pointmass


@pytest.mark.slow
def test_pointmass_learns_and_promotes_through_all_stages(tmp_path):
    require_pointmass()
    start = time.time()
    cfg = compose(
        [
            "task=pointmass",
            "curriculum=distance",
            "total_frames=400000",
            "curriculum.after_last=stop",
            "logger.progress=false",
            "seed=1",
        ]
    )
    result = train(cfg, tmp_path / "run")
    minutes = (time.time() - start) / 60
    timeline = read_timeline(tmp_path / "run" / "timeline.csv")
    assert [r["name"] for r in timeline] == ["distance_0.25", "distance_0.5", "distance_1"]
    assert all(r["metric"] == "eval/solved_fraction" and r["end_frame"] for r in timeline), timeline
    assert result.curriculum_finished and result.stage == 2
    last = read_metrics(tmp_path / "run" / "metrics.csv")["eval/solved_fraction"][-1][1]
    assert last >= 0.55
    assert minutes < 10, f"took {minutes:.1f} min"
    print(
        f"promoted through 3 stages in {result.frames} frames, {minutes:.1f} min; "
        f"final eval solved fraction {last:.3f}"
    )
