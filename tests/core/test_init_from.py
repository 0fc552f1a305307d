"""init_from (a new run from another run's weights) and curriculum.start_stage."""

from __future__ import annotations

import pytest
import torch

from curriculum_rl import StageRecord
from curriculum_rl.cli import show
from curriculum_rl.config.errors import ConfigError
from curriculum_rl.train.checkpoint import load_checkpoint, save_checkpoint
from curriculum_rl.train.learner import check_init_from
from curriculum_rl.train.run_dir import load_events, read_timeline
from curriculum_rl.train.trainer import Trainer, train
from tests.core.test_cli import run_cli
from tests.helpers import TINY, compose, require_pointmass

STAGES = ["distance_0.25", "distance_0.5", "distance_1"]


def cfg_of(*extra):
    return compose(["task=pointmass", "curriculum=distance", *TINY, *extra])


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """A finished pointmass run with a non-default LSTM size (the preset's is 64)."""
    require_pointmass()
    run = tmp_path_factory.mktemp("source") / "run"
    train(cfg_of("total_frames=1600", "algo.lstm_hidden=32"), run)
    return run


def same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)


def test_init_from_copies_the_learner_and_starts_a_new_run_at_the_chosen_stage(source, tmp_path):
    _, saved = load_checkpoint(source)
    run = tmp_path / "new"
    cfg = cfg_of("total_frames=800", "seed=5", f"init_from={source}", "curriculum.start_stage=2")
    trainer = Trainer(cfg, run)
    # networks, with their sizes from the checkpoint's config
    assert trainer.cfg.algo.lstm_hidden == 32 and trainer.actor.trunk.lstm.hidden_size == 32
    assert cfg.algo.lstm_hidden == 64  # the caller's config is left alone
    same(trainer.actor.state_dict(), saved.actor)
    same(trainer.critic.state_dict(), saved.critic)
    assert trainer.obs_norm.count.item() == saved.actor["trunk.obs_norm.count"].item() > 1
    scaler = trainer.reward_scaler.state_dict()
    same(
        {k: v for k, v in scaler.items() if k.startswith("stats.")},
        {k: v for k, v in saved.reward_scaler.items() if k.startswith("stats.")},
    )
    assert not scaler["returns"].any()  # this run's episodes start afresh
    moments = trainer.ppo.state_dict()["state"]
    assert moments and all(
        torch.equal(moments[i]["exp_avg"], saved.optimizer["state"][i]["exp_avg"]) for i in moments
    )
    # a new run: frames 0, the curriculum at the chosen stage, nothing resumed
    assert trainer.counters.frames == 0 and trainer.stage_best.state is None
    assert trainer.curriculum.index == 2
    assert trainer.curriculum.timeline == [StageRecord(2, "distance_1", 0)]
    result = trainer.run_training()
    assert result.frames == 800 and result.stage == 2
    rows = read_timeline(run / "timeline.csv")
    assert (rows[0]["index"], rows[0]["name"], rows[0]["start_frame"]) == ("2", "distance_1", "0")
    events = load_events(run / "events.jsonl")
    assert [e["event"] for e in events][:3] == ["start", "init_from", "stage_start"]
    init = events[1]
    assert init["path"] == str(load_checkpoint(source)[0]) and init["source_frames"] == 1600
    assert init["taken"] == [
        "actor",
        "critic",
        "observation normaliser",
        "reward-scaler statistics",
        "optimizer",
    ]
    assert init["optimizer"] == "loaded" and init["architecture"]["lstm_hidden"] == 32
    assert init["start_stage"] == "distance_1" and events[2]["stage"] == 2
    assert load_checkpoint(run)[1].counters.frames == 800
    assert load_checkpoint(source)[1].counters.frames == 1600  # the source is untouched


def test_an_optimizer_state_of_other_shapes_is_skipped_and_said_so(source, tmp_path):
    path, state = load_checkpoint(source)
    state.optimizer["state"][0]["exp_avg"] = torch.zeros(3)
    odd = save_checkpoint(tmp_path / "odd.pt", state)
    trainer = Trainer(cfg_of("total_frames=400", f"init_from={odd}"), tmp_path / "new")
    assert not trainer.ppo.state_dict()["state"]  # a fresh Adam
    same(trainer.actor.state_dict(), state.actor)
    trainer.run_training()
    init = next(
        e for e in load_events(tmp_path / "new" / "events.jsonl") if e["event"] == "init_from"
    )
    assert "optimizer" not in init["taken"]
    assert init["optimizer"].startswith("not loaded: parameter 0 has shape (3,) there")


def test_command_line_sizes_that_conflict_with_the_checkpoint_are_refused(source, tmp_path):
    cfg = cfg_of(f"init_from={source}", "algo.lstm_hidden=128")
    with pytest.raises(ConfigError, match="algo.lstm_hidden=128 conflicts with init_from=.*32"):
        check_init_from(cfg, tmp_path / "new", {"algo.lstm_hidden"})
    check_init_from(cfg_of(f"init_from={source}"), tmp_path / "new", {"seed"})  # not set: taken
    out = run_cli(
        "task=pointmass",
        *TINY,
        f"init_from={source}",
        "algo.lstm_hidden=128",
        f"run_dir={tmp_path / 'cli'}",
        check=False,
    )
    assert out.returncode == 2 and "conflicts with init_from" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "cli" / "metrics.csv").exists()


def test_init_from_with_resume_is_an_error_but_resume_auto_continues_its_own_run(source, tmp_path):
    with pytest.raises(ConfigError, match="starts a new run and resume=.* continues one"):
        Trainer(cfg_of(f"init_from={source}", f"resume={source}"), tmp_path / "x")
    run = tmp_path / "auto"
    train(cfg_of("total_frames=400", f"init_from={source}", "resume=auto"), run)
    train(cfg_of("total_frames=800", f"init_from={source}", "resume=auto"), run)  # a requeue
    kinds = [e["event"] for e in load_events(run / "events.jsonl")]
    assert kinds.count("init_from") == 1 and kinds.count("resume") == 1
    # resume=<dir> of that run: its saved config names the same init_from, no conflict
    out = run_cli("task=pointmass", f"resume={run}", "total_frames=1200", check=False)
    assert out.returncode == 0, out.stderr
    kinds = [e["event"] for e in load_events(run / "events.jsonl")]
    assert kinds.count("init_from") == 1 and kinds.count("resume") == 2


def test_start_stage_without_init_from_by_name_or_index_and_unknown_names(tmp_path):
    require_pointmass()
    trainer = Trainer(cfg_of("curriculum.start_stage=distance_0.5"), tmp_path / "a")
    assert trainer.curriculum.index == 1 and trainer.curriculum.timeline[0].start_frame == 0
    assert Trainer(cfg_of("curriculum.start_stage=2"), tmp_path / "b").curriculum.index == 2
    with pytest.raises(ConfigError, match="start_stage='far'.*stages: " + ", ".join(STAGES)):
        Trainer(cfg_of("curriculum.start_stage=far"), tmp_path / "c")


def test_show_lists_every_stage_whatever_the_start_stage(capsys):
    require_pointmass()
    table = show(cfg_of("curriculum.start_stage=2"))
    assert all(name in table for name in STAGES) and "3 stages" in table
