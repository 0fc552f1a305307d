"""Stage hand-off: the next stage starts from the previous stage's best evaluation (weights,
normaliser, optimizer and reward-scaler state), or from the current weights; it survives resume."""

from __future__ import annotations

import copy
import math

import pytest
import torch

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.train import evaluation as evaluation_module
from curriculum_rl.train.checkpoint import checkpoint_path, load_checkpoint
from curriculum_rl.train.collection import ExperienceCollector
from curriculum_rl.train.run_dir import load_events, read_timeline
from curriculum_rl.train.trainer import Trainer, train
from tests.helpers import TINY, compose, require_pointmass


class _Result:
    def __init__(self, value: float) -> None:
        self.value = value

    def summary(self, prefix: str) -> dict[str, float]:
        return {f"{prefix}solved_fraction": self.value}


class ScriptedEval:
    """Stands in for ``evaluate``: returns scripted solved fractions and records the learner
    state (actor, optimizer, reward-scaler statistics) each evaluation saw."""

    def __init__(self, values: list[float]) -> None:
        self.values = list(values)
        self.trainer: Trainer | None = None
        self.seen: list[dict] = []

    def __call__(self, _factory, actor, params, *args, **kwargs):
        t = self.trainer
        self.seen.append(
            copy.deepcopy(
                {
                    "frames": t.counters.frames,
                    "actor": actor.state_dict(),
                    "optimizer": t.ppo.state_dict(),
                    "reward_scaler": t.reward_scaler.state_dict(),
                }
            )
        )
        return [_Result(self.values.pop(0)) for _ in params]


def cfg_of(*extra):
    # Budget stages of 2400 frames, 400-frame batches, an evaluation every 800 frames: stage 0
    # is evaluated at 800, 1600 and 2400 and promoted at 2400.
    return compose(
        [
            "task=pointmass",
            "task.name=faulty",
            "curriculum.name=budget",
            "curriculum.params.frames=2400",
            "task.env.episode_steps=50",
            *TINY,
            *extra,
        ]
    )


def scripted_trainer(monkeypatch, cfg, run, values):
    script = ScriptedEval(values)
    monkeypatch.setattr(evaluation_module, "evaluate", script)
    trainer = Trainer(cfg, run)
    script.trainer = trainer
    return trainer, script


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)


def differs(a: dict, b: dict) -> bool:
    return any(not torch.equal(a[k], b[k]) for k in a)


def reward_stats(state: dict) -> dict:
    return {k: v for k, v in state.items() if k.startswith("stats.")}


def optimizer_moments(state: dict) -> dict:
    return {f"{i}.{k}": v for i, s in state["state"].items() for k, v in s.items()}


def stage_start(run, stage):
    return next(
        e
        for e in load_events(run / "events.jsonl")
        if e["event"] == "stage_start" and e["stage"] == stage
    )


def test_next_stage_starts_from_the_best_evaluation_not_the_last(faulty, monkeypatch, tmp_path):
    run = tmp_path / "run"
    trainer, script = scripted_trainer(
        monkeypatch, cfg_of("total_frames=2800"), run, [0.2, 0.9, 0.1, 0.5]
    )
    result = trainer.run_training()
    assert result.stage == 1
    at = {s["frames"]: s for s in script.seen}
    assert sorted(at) == [800, 1600, 2400, 2800]
    best, last = at[1600], at[2400]
    assert differs(best["actor"], last["actor"])  # training moved the weights after the best
    # The checkpoint written right after the transition holds the new stage's starting state.
    _, start = load_checkpoint(checkpoint_path(run / "checkpoints", 2400))
    assert start.curriculum["index"] == 1
    assert_same(start.actor, best["actor"])
    assert "trunk.obs_norm.mean" in start.actor  # the normaliser came with the weights
    assert_same(optimizer_moments(start.optimizer), optimizer_moments(best["optimizer"]))
    assert_same(reward_stats(start.reward_scaler), reward_stats(best["reward_scaler"]))
    assert start.stage_best is None  # the new stage has no evaluation yet
    event = stage_start(run, 1)
    assert (event["handoff"], event["handoff_frame"], event["handoff_value"]) == ("best", 1600, 0.9)
    row = read_timeline(run / "timeline.csv")[1]
    assert (row["handoff"], row["handoff_frame"], row["handoff_value"]) == ("best", "1600", "0.9")
    assert read_timeline(run / "timeline.csv")[0]["handoff"] == ""  # the run's first stage
    # the hand-off is in the timeline before the stage's checkpoint is written
    record = start.curriculum["timeline"][1]
    assert (record["handoff"], record["handoff_frame"], record["handoff_value"]) == (
        "best",
        1600,
        0.9,
    )


def test_handoff_current_keeps_the_weights_at_promotion(faulty, monkeypatch, tmp_path):
    run = tmp_path / "run"
    cfg = cfg_of("total_frames=2800", "curriculum.handoff=current")
    trainer, script = scripted_trainer(monkeypatch, cfg, run, [0.2, 0.9, 0.1, 0.5])
    trainer.run_training()
    last = next(s for s in script.seen if s["frames"] == 2400)
    _, start = load_checkpoint(checkpoint_path(run / "checkpoints", 2400))
    assert_same(start.actor, last["actor"])
    event = stage_start(run, 1)
    assert (event["handoff"], event["handoff_frame"], event["handoff_value"]) == (
        "current",
        2400,
        0.1,
    )
    assert "handoff_note" not in event
    row = read_timeline(run / "timeline.csv")[1]
    assert (row["handoff"], row["handoff_frame"], row["handoff_value"]) == (
        "current",
        "2400",
        "0.1",
    )
    assert start.curriculum["timeline"][1]["handoff"] == "current"


def test_a_reset_applies_to_the_weights_handed_over(faulty, monkeypatch, tmp_path):
    """The hand-off comes before the resets: the new stage starts from the best snapshot's
    weights with a fresh optimizer and fresh normaliser statistics, not the snapshot's."""
    run = tmp_path / "run"
    cfg = cfg_of(
        "total_frames=2800", "curriculum.reset_optimizer=true", "curriculum.reset_normalizer=true"
    )
    trainer, script = scripted_trainer(monkeypatch, cfg, run, [0.2, 0.9, 0.1, 0.5])
    trainer.run_training()
    best = next(s for s in script.seen if s["frames"] == 1600)
    _, start = load_checkpoint(checkpoint_path(run / "checkpoints", 2400))
    assert optimizer_moments(best["optimizer"]) and not start.optimizer["state"]
    weights = [k for k in start.actor if "obs_norm" not in k]
    assert_same({k: start.actor[k] for k in weights}, {k: best["actor"][k] for k in weights})
    assert best["actor"]["trunk.obs_norm.count"] > 1
    assert float(start.actor["trunk.obs_norm.count"]) < 1  # reset after the hand-off
    assert float(start.reward_scaler["stats.count"]) < 1
    event = stage_start(run, 1)
    assert event["reset_optimizer"] is True and event["reset_normalizer"] is True
    assert (event["handoff"], event["handoff_frame"]) == ("best", 1600)


def test_without_an_evaluated_snapshot_the_handoff_falls_back_to_current(
    faulty, monkeypatch, tmp_path
):
    run = tmp_path / "run"
    # NaN evaluations give no snapshot; the budget still promotes at 2400.
    nan = float("nan")
    trainer, _ = scripted_trainer(monkeypatch, cfg_of("total_frames=2400"), run, [nan] * 3)
    trainer.run_training()
    event = stage_start(run, 1)
    assert event["handoff"] == "current" and event["handoff_frame"] == 2400
    assert "no best-evaluation snapshot of stage 0" in event["handoff_note"]


def test_the_snapshot_survives_resume(faulty, monkeypatch, tmp_path):
    run = tmp_path / "run"
    # First run: evaluations at 800, 1600 (the best) and the run's final one at 2000.
    first, script = scripted_trainer(monkeypatch, cfg_of("total_frames=2000"), run, [0.2, 0.9, 0.1])
    first.run_training()
    best = next(s for s in script.seen if s["frames"] == 1600)
    _, saved = load_checkpoint(run)
    snapshot = saved.stage_best
    assert (snapshot["stage"], snapshot["frame"], snapshot["value"]) == (0, 1600, 0.9)
    assert snapshot["metric"] == "eval/solved_fraction"
    assert_same(snapshot["actor"], best["actor"])
    assert differs(saved.actor, best["actor"])
    assert _plain(saved.stage_best)  # weights-only loadable: tensors and plain data
    # Resumed: the next evaluation (2800, worse) promotes; the stage still starts from 1600.
    second, script2 = scripted_trainer(
        monkeypatch, cfg_of("total_frames=3200", f"resume={run}"), run, [0.05, 0.3]
    )
    assert second.stage_best.state["frame"] == 1600
    second.run_training()
    assert [s["frames"] for s in script2.seen] == [2800, 3200]
    _, start = load_checkpoint(checkpoint_path(run / "checkpoints", 2800))
    assert start.curriculum["index"] == 1
    assert_same(start.actor, best["actor"])
    assert stage_start(run, 1)["handoff_frame"] == 1600


def test_the_collector_gets_the_handed_over_weights(faulty, monkeypatch, tmp_path):
    synced: list[tuple[int, dict]] = []
    original = ExperienceCollector.sync_policy

    def spy(self):
        synced.append((holder.counters.frames, copy.deepcopy(holder.actor.state_dict())))
        original(self)

    monkeypatch.setattr(ExperienceCollector, "sync_policy", spy)
    cfg = cfg_of("total_frames=2400", "collector.workers=2")
    holder, script = scripted_trainer(monkeypatch, cfg, tmp_path / "run", [0.2, 0.9, 0.1])
    holder.run_training()
    best = next(s for s in script.seen if s["frames"] == 1600)["actor"]
    at_promotion = [weights for frames, weights in synced if frames == 2400]
    # after the update (the trained weights), then after the hand-off (the best ones)
    assert len(at_promotion) == 2 and differs(at_promotion[0], best)
    assert_same(at_promotion[1], best)


def test_handoff_value_is_checked():
    require_pointmass()
    with pytest.raises(ConfigError, match="curriculum.handoff='last'; choices: best, current"):
        train(compose(["task=pointmass", *TINY, "curriculum.handoff=last"]), "unused")


def _plain(value) -> bool:
    if isinstance(value, dict):
        return all(isinstance(k, (str, int)) and _plain(v) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return all(_plain(v) for v in value)
    return value is None or isinstance(value, (torch.Tensor, str, int, float, bool))


class _Snapshots:
    """A learner stand-in whose snapshot says when it was taken."""

    def __init__(self) -> None:
        self.frame = 0

    def snapshot(self) -> dict[str, int]:
        return {"taken_at": self.frame}


@pytest.mark.parametrize("higher_is_better", [True, False])
def test_a_tied_evaluation_keeps_the_later_snapshot_a_worse_one_does_not(higher_is_better):
    """Solved fractions tie (at 0 for whole stages early on): the later snapshot has trained
    more at the same score, so it is the one handed over."""
    from curriculum_rl.train.learner import StageBest

    best, learner = StageBest(higher_is_better), _Snapshots()
    worse = -1.0 if higher_is_better else 1.0
    for frame, value in ((100, 0.0), (200, 0.0), (300, worse), (400, math.nan), (500, None)):
        learner.frame = frame
        best.observe(learner, 0, frame, "eval/solved_fraction", value)
    assert best.state["frame"] == best.state["taken_at"] == 200
    assert best.take(0)["value"] == 0.0 and best.take(0) is None
