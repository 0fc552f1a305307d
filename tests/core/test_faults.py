"""Faults stop the run clearly and keep what was saved; instabilities only end episodes."""

from __future__ import annotations

import pytest

from curriculum_rl.train.checkpoint import CheckpointError, list_checkpoints, load_checkpoint
from curriculum_rl.train.collection import EnvWorkerError
from curriculum_rl.train.ppo import TrainingDivergedError
from curriculum_rl.train.run_dir import load_events, read_metrics
from curriculum_rl.train.trainer import train
from tests.helpers import TINY, RunsCode, compose


@pytest.fixture(autouse=True)
def _faulty_task(faulty):
    """Every test here may use the ``faulty`` task."""


def cfg(*extra):
    return compose(
        [
            "task=pointmass",
            "task.name=faulty",
            "curriculum.name=budget",
            "task.env.episode_steps=50",
            *TINY,
            "checkpoint.every_frames=800",
            *extra,
        ]
    )


@pytest.mark.parametrize(
    ("fault", "message"),
    [("nan_after=250", "non-finite observation"), ("nan_reward_after=250", "non-finite PPO loss")],
)
def test_non_finite_values_stop_the_run_and_keep_the_last_good_checkpoint(tmp_path, fault, message):
    run = tmp_path / "run"
    # 8 envs step 50 times per 400-frame batch: the fault starts in the 6th batch (frame 2000+)
    with pytest.raises(TrainingDivergedError, match=f"{message}.*last good checkpoint is .*ckpt_"):
        train(cfg("total_frames=8000", f"curriculum.params.{fault}"), run)
    kept = list_checkpoints(run / "checkpoints")
    assert kept and int(kept[-1].stem.split("_")[1]) <= 2000
    _, state = load_checkpoint(kept[-1])  # intact and loadable
    assert state.counters.frames <= 2000
    fault_events = [e for e in load_events(run / "events.jsonl") if e["event"] == "fault"]
    assert len(fault_events) == 1 and message in fault_events[0]["message"]


def test_a_dead_env_worker_is_reported_with_its_cause(tmp_path):
    with pytest.raises(EnvWorkerError, match="simulated simulator crash"):
        train(
            cfg("total_frames=8000", "collector.workers=2", "curriculum.params.raise_after=120"),
            tmp_path / "run",
        )
    assert any(e["event"] == "fault" for e in load_events(tmp_path / "run" / "events.jsonl"))


def test_an_in_process_env_error_keeps_its_own_type_and_message(tmp_path):
    with pytest.raises(RuntimeError, match="simulated simulator crash"):
        train(cfg("total_frames=8000", "curriculum.params.raise_after=120"), tmp_path / "run")


def test_instabilities_end_episodes_are_counted_and_never_stop_the_run(tmp_path):
    result = train(cfg("total_frames=2400", "curriculum.params.unstable_every=3"), tmp_path / "run")
    assert result.frames == 2400
    unstable = read_metrics(tmp_path / "run" / "metrics.csv")["train/unstable_episodes"]
    assert sum(v for _, v in unstable) > 0


def test_missing_and_corrupt_checkpoints_give_clear_errors(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "nope.pt")
    with pytest.raises(CheckpointError, match="no checkpoint found in"):
        load_checkpoint(tmp_path)
    bad = tmp_path / "checkpoints" / "ckpt_000000000800.pt"
    bad.parent.mkdir()
    bad.write_bytes(b"PK\x03\x04 this is not a checkpoint")
    with pytest.raises(CheckpointError, match="unreadable.*earlier checkpoint"):
        load_checkpoint(tmp_path)
    with pytest.raises(CheckpointError, match="unreadable"):
        train(cfg("total_frames=800", f"resume={tmp_path}"), tmp_path / "run")


def test_a_crafted_checkpoint_is_refused_without_running(tmp_path):
    """Checkpoints are shared: loading one may build only tensors, numpy RNG state and plain
    containers, so one that names a callable fails before anything in it runs."""
    import torch

    marker = tmp_path / "ran"
    path = tmp_path / "checkpoints" / "ckpt_000000000100.pt"
    path.parent.mkdir()
    torch.save({"format": 1, "actor": {}, "config": RunsCode(str(marker))}, path)
    with pytest.raises(CheckpointError, match=r"refers to posix\.system.*nothing in it was run"):
        load_checkpoint(tmp_path)
    assert not marker.exists()


def test_resume_auto_falls_back_to_the_newest_readable_checkpoint(tmp_path, caplog):
    """A requeued job after a crash mid-write: resume=auto skips the truncated newest checkpoint
    and says which one it used; naming the corrupt file explicitly stays an error."""
    run = tmp_path / "run"
    train(cfg("total_frames=1600", "checkpoint.every_frames=800"), run)
    kept = list_checkpoints(run / "checkpoints")
    newest = kept[-1]
    newest.write_bytes(newest.read_bytes()[:1000])  # truncated, as a crash mid-write leaves it
    result = train(cfg("total_frames=2400", "resume=auto"), run)
    assert result.frames == 2400
    assert f"continuing from {kept[-2]}" in caplog.text
    resumed = [e for e in load_events(run / "events.jsonl") if e["event"] == "resume"]
    assert resumed[-1]["checkpoint"] == str(kept[-2])
    assert str(newest) in resumed[-1]["skipped_unreadable"][0]
    with pytest.raises(CheckpointError, match="unreadable"):
        load_checkpoint(newest)
