"""Resuming elsewhere: another env count, recorded versions, a warning where they changed."""

from __future__ import annotations

import dataclasses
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
    assert after.reward_scaler["returns"].shape == (4,)
    # the reward statistics carried over (and kept counting), only the per-env returns restarted
    assert after.reward_scaler["stats.count"] > before.reward_scaler["stats.count"]


def test_versions_are_recorded_and_a_change_is_warned_about_on_resume(tmp_path, caplog):
    require_pointmass()
    run = tmp_path / "run"
    train(cfg("total_frames=800"), run)
    path, state = load_checkpoint(run)
    versions = json.loads((run / "versions.json").read_text())
    assert versions == state.versions
    assert versions["torch"] and versions["mujoco"] and versions["curriculum-rl"] == "0.1.0"
    save_checkpoint(
        path, dataclasses.replace(state, versions={**state.versions, "torch": "1.11.0"})
    )
    train(cfg("total_frames=1600", f"resume={run}"), run)
    assert f"torch 1.11.0 -> {versions['torch']}" in caplog.text
    (event,) = [e for e in load_events(run / "events.jsonl") if e["event"] == "versions_changed"]
    assert event["changes"] == {"torch": ["1.11.0", versions["torch"]]}
    assert len(list_checkpoints(run / "checkpoints")) >= 2


def test_a_resume_after_a_crash_keeps_the_metrics_it_writes(tmp_path):
    """A crash after the 800-frame checkpoint left metric rows up to 2400: the resumed run moves
    them aside and its own rows land in metrics.csv (it used to write into the replaced file)."""
    from curriculum_rl.train.run_dir import read_metrics

    require_pointmass()
    run = tmp_path / "run"
    train(cfg("total_frames=2400", "checkpoint.every_frames=800", "checkpoint.keep_last=5"), run)
    for later in list_checkpoints(run / "checkpoints")[1:]:
        later.unlink()
    train(cfg("total_frames=2400", f"resume={run}"), run)
    frames = [f for f, _ in read_metrics(run / "metrics.csv")["train/episodes"]]
    assert frames == [400, 800, 1200, 1600, 2000, 2400]
    discarded = [f for f, _ in read_metrics(run / "metrics.discarded.csv")["train/episodes"]]
    assert discarded == [1200, 1600, 2000, 2400]


def test_the_learning_curve_is_redrawn_without_rereading_metrics_csv(tmp_path, monkeypatch):
    from curriculum_rl.train import plots

    require_pointmass()

    def no_reread(path):
        raise AssertionError(f"the learning curve re-read {path}")

    monkeypatch.setattr(plots, "read_metrics", no_reread)
    run = tmp_path / "run"
    train(cfg("total_frames=1600", "logger.plot=true"), run)
    assert (run / "learning_curve.png").stat().st_size > 10_000


def test_resume_continues_the_saved_config_with_the_command_lines_overrides_on_top(tmp_path):
    """A forgotten override cannot change a resumed run; a given one applies and is printed;
    one that would break the run is refused."""
    from tests.core.test_cli import run_cli

    require_pointmass()
    run = tmp_path / "run"
    run_cli("task=pointmass", *TINY, "total_frames=800", "algo.lr=0.0001", f"run_dir={run}")
    out = run_cli("task=pointmass", "total_frames=1600", "algo.epochs=2", f"resume={run}")
    log = (run / "cli.log").read_text()  # the project's lines go to Hydra's job log too
    assert "resume: the config saved in" in log and "resume: the config saved in" in out.stdout
    assert "algo.epochs 1 -> 2" in log and "total_frames 800 -> 1600" in log
    _, state = load_checkpoint(run)
    saved = state.config
    assert saved["algo"]["lr"] == 0.0001  # from the saved config, not the default
    assert saved["algo"]["epochs"] == 2 and saved["collector"]["num_envs"] == 8  # TINY kept
    for bad, message in (
        (["task=hand_pose"], "task=hand_pose on resume, but the run is task=pointmass"),
        (["task=pointmass", "algo.lstm_hidden=32"], "algo.lstm_hidden=32 on resume"),
        (["task=pointmass", "curriculum=budget"], "curriculum=budget on resume"),
    ):
        failed = run_cli(*bad, "total_frames=2400", f"resume={run}", check=False)
        assert failed.returncode == 2 and message in failed.stderr, failed.stderr
        assert "Traceback" not in failed.stderr


def test_a_stop_requested_mid_batch_drops_the_partial_batch(tmp_path):
    """Late stages collect 4096 steps per env per batch: a preemption's warning must not wait
    for the whole batch. Collection stops after the current rollout and nothing is counted."""
    from types import SimpleNamespace

    from curriculum_rl.train.trainer import Trainer

    require_pointmass()
    trainer = Trainer(
        cfg("algo.steps_per_env=200", "collector.rollout_length=50", "total_frames=8000"),
        tmp_path / "run",
    )
    stop = SimpleNamespace(requested=None)
    calls = []

    class Collector:
        def next_batch(self):
            calls.append(1)
            stop.requested = "SIGUSR2"  # arrives during the first rollout
            return object()

    trainer._collector = Collector()
    assert trainer._collect(200, stop) is None
    assert len(calls) == 1 and trainer.counters.frames == 0 and trainer.counters.iterations == 0
