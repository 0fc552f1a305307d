"""Resuming elsewhere: another env count, recorded versions, a warning where they changed."""

from __future__ import annotations

import json

from curriculum_rl.train.checkpoint import list_checkpoints, load_checkpoint, save_checkpoint
from curriculum_rl.train.run_dir import load_events
from curriculum_rl.train.trainer import train
from tests.helpers import TINY, compose, require_pointmass


def cfg(*extra: str):
    return compose(["task=pointmass", *TINY, *extra])


def test_a_run_resumes_with_another_env_count_and_worker_layout(tmp_path):
    require_pointmass()
    run = tmp_path / "run"
    train(cfg("total_frames=800"), run)
    _, before = load_checkpoint(run)
    result = train(
        cfg("total_frames=1600", f"resume={run}", "collector.num_envs=4", "eval.num_envs=4"), run
    )
    assert result.frames == 1600
    _, after = load_checkpoint(run)
    assert after["reward_scaler"]["returns"].shape == (4,)
    # the reward statistics carried over (and kept counting), only the per-env returns restarted
    assert after["reward_scaler"]["stats.count"] > before["reward_scaler"]["stats.count"]


def test_versions_are_recorded_and_a_change_is_warned_about_on_resume(tmp_path, capsys):
    require_pointmass()
    run = tmp_path / "run"
    train(cfg("total_frames=800"), run)
    path, payload = load_checkpoint(run)
    versions = json.loads((run / "versions.json").read_text())
    assert versions == payload["versions"]
    assert versions["torch"] and versions["mujoco"] and versions["curriculum-rl"] == "0.1.0"
    save_checkpoint(path, {**payload, "versions": {**payload["versions"], "torch": "1.11.0"}})
    train(cfg("total_frames=1600", f"resume={run}"), run)
    assert f"torch 1.11.0 -> {versions['torch']}" in capsys.readouterr().err
    (event,) = [e for e in load_events(run / "events.jsonl") if e["event"] == "versions_changed"]
    assert event["changes"] == {"torch": ["1.11.0", versions["torch"]]}
    assert len(list_checkpoints(run / "checkpoints")) >= 2
