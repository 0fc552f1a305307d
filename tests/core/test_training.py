"""Training mechanics with tiny budgets: promotion, transitions, run directory, resume."""

from __future__ import annotations

import json
import math

import pytest
import torch

from curriculum_rl.train.checkpoint import list_checkpoints, load_checkpoint, safe_torch_load
from curriculum_rl.train.run_dir import load_events, read_metrics, read_timeline
from curriculum_rl.train.trainer import Trainer, train
from tests.helpers import TINY, compose, require_pointmass


def faulty_cfg(*extra):
    # 50-step episodes and 50-step rollouts of 8 envs: episodes end exactly at batch ends.
    return compose(
        [
            "task=pointmass",
            "task.name=faulty",
            "curriculum.name=budget",
            "task.env.episode_steps=50",
            *TINY,
            *extra,
        ]
    )


def test_budget_promotions_apply_params_and_algo_overrides(faulty, tmp_path):
    cfg = faulty_cfg("total_frames=4800", "curriculum.params.frames=1600")
    trainer = Trainer(cfg, tmp_path / "run")
    trainer.curriculum.stages[2].algo = {"lr": 0.0123, "clip_epsilon": 0.11}
    result = trainer.run_training()
    assert result.stage == 2 and result.frames == 4800
    timeline = read_timeline(tmp_path / "run" / "timeline.csv")
    # Stage 1 starts at 1600 but its params reach the envs only at their next episode start:
    # the batch right after the promotion (400 frames) still runs stage-0 episodes and does not
    # count, so stage 1's 1600-frame budget is spent at 3600, promoted at the eval at 4000.
    assert [int(r["start_frame"]) for r in timeline] == [0, 1600, 4000]
    assert "frame budget" in timeline[0]["reason"]
    env = trainer._collector._env.batched
    assert env._pending.target_distance == 0.75  # stage 2's params reached the env
    assert trainer.ppo.optimizer.param_groups[0]["lr"] == 0.0123
    assert float(trainer.ppo.loss.clip_epsilon) == pytest.approx(0.11)
    events = load_events(tmp_path / "run" / "events.jsonl")
    starts = [e for e in events if e["event"] == "stage_start"]
    assert [e["stage"] for e in starts] == [0, 1, 2] and starts[2]["algo"]["lr"] == 0.0123
    # each transition wrote a checkpoint that is kept
    saved = {int(p.stem.split("_")[1]) for p in list_checkpoints(tmp_path / "run" / "checkpoints")}
    assert {1600, 3200, 4800} <= saved


def test_frames_under_an_old_stage_do_not_count_for_the_new_one(faulty, tmp_path):
    # 25-step rollouts (200 frames): the promotion at 600 frames (step 75) falls in the middle
    # of the envs' second episodes, which finish under stage 0 during the next rollout.
    cfg = faulty_cfg(
        "total_frames=1200",
        "curriculum.params.frames=600",
        "collector.rollout_length=25",
        "algo.steps_per_env=25",
        "algo.sequence_length=25",
        "algo.minibatch_size=200",
        "eval.every_frames=200",
    )
    train(cfg, tmp_path / "run")
    series = dict(read_metrics(tmp_path / "run" / "metrics.csv")["curriculum/frames_in_stage"])
    assert [series[f] for f in (200, 400, 600)] == [200, 400, 0]  # promoted at 600
    assert [series[f] for f in (800, 1000, 1200)] == [0, 200, 400]


def test_run_directory_holds_config_metrics_timeline_checkpoints_and_figure(tmp_path):
    require_pointmass()
    cfg = compose(
        ["task=pointmass", *TINY, "total_frames=2400", "logger.plot=true", "eval.final_task=true"]
    )
    result = train(cfg, tmp_path / "run")
    run = tmp_path / "run"
    for name in (
        "config.yaml",
        "metrics.csv",
        "timeline.csv",
        "events.jsonl",
        "learning_curve.png",
    ):
        assert (run / name).is_file(), name
    metrics = read_metrics(run / "metrics.csv")
    prefixes = {k.split("/")[0] for k in metrics}
    assert prefixes == {"train", "eval", "curriculum", "time"}
    for key in (
        "eval/solved_fraction",
        "eval/solved_fraction_sem",
        "eval/final/solved_fraction",
        "train/loss_objective",
        "train/episode_return",
        "time/fps",
    ):
        assert key in metrics, key
    assert result.frames == 2400
    path, state = load_checkpoint(run)
    assert state.counters.frames == 2400
    on_disk = safe_torch_load(path)
    assert {"actor", "critic", "optimizer", "reward_scaler", "curriculum", "rng", "config"} <= set(
        on_disk
    )
    assert on_disk["counters"]["frames"] == 2400
    assert "obs_norm.mean" in " ".join(state.actor)  # normaliser statistics are saved


def test_resume_continues_at_the_same_stage_and_frame_count(faulty, tmp_path):
    run = tmp_path / "run"
    first = train(faulty_cfg("total_frames=2400", "curriculum.params.frames=1600"), run)
    assert (first.stage, first.frames) == (1, 2400)
    _, saved = load_checkpoint(run)
    cfg = faulty_cfg("total_frames=4000", "curriculum.params.frames=1600", f"resume={run}")
    trainer = Trainer(cfg, run)
    assert trainer.counters.frames == 2400 and trainer.curriculum.index == 1
    assert trainer.counters.frames_in_stage == saved.counters.frames_in_stage
    for name, value in trainer.actor.state_dict().items():
        torch.testing.assert_close(value, saved.actor[name])
    result = trainer.run_training()
    assert (result.stage, result.frames) == (2, 4000)
    # the same stage starts as without the interruption (see the budget test above)
    assert [int(r["start_frame"]) for r in read_timeline(run / "timeline.csv")] == [0, 1600, 4000]
    kinds = [e["event"] for e in load_events(run / "events.jsonl")]
    assert kinds.count("resume") == 1 and (run / "config.resumed_2400.yaml").exists()


def test_multiple_env_workers_train_and_promote(faulty, tmp_path):
    cfg = faulty_cfg("total_frames=4000", "curriculum.params.frames=1600", "collector.workers=2")
    result = train(cfg, tmp_path / "run")
    assert (result.stage, result.frames) == (2, 4000)


def test_unknown_curriculum_for_the_task_fails_before_any_work(tmp_path):
    require_pointmass()
    from curriculum_rl.config.errors import ConfigError

    with pytest.raises(ConfigError, match="curriculum choices"):
        Trainer(compose(["task=pointmass", "curriculum.name=sds"]), tmp_path / "run")
    assert not (tmp_path / "run" / "metrics.csv").exists()


def test_timeline_reports_the_promoting_metric(tmp_path):
    require_pointmass()
    # a threshold of 0 promotes at the first full window: the mechanics, not the learning
    cfg = compose(
        [
            "task=pointmass",
            *TINY,
            "total_frames=2400",
            "curriculum.params.threshold=0.0",
            "curriculum.params.final_threshold=0.0",
            "curriculum.params.window=1",
            "curriculum.after_last=stop",
        ]
    )
    result = train(cfg, tmp_path / "run")
    rows = read_timeline(tmp_path / "run" / "timeline.csv")
    assert result.curriculum_finished and len(rows) == 3
    assert all(r["metric"] == "eval/solved_fraction" for r in rows)
    assert json.loads(json.dumps(rows))[0]["reason"].startswith("eval/solved_fraction")


def test_resume_auto_starts_fresh_then_continues_the_run_directory(faulty, tmp_path):
    run = tmp_path / "run"
    first = train(faulty_cfg("total_frames=1600", "resume=auto"), run)
    assert first.frames == 1600
    second = train(faulty_cfg("total_frames=2400", "resume=auto"), run)
    assert second.frames == 2400
    assert [e["event"] for e in load_events(run / "events.jsonl")].count("resume") == 1


def test_a_stage_can_unroll_the_lstm_through_whole_env_runs(faulty, tmp_path):
    # As the late SDS steps do: sequences as long as an env's part of the batch (here 200
    # steps = four 50-step episodes, so episodes start inside each sequence).
    cfg = faulty_cfg("total_frames=4000", "curriculum.params.frames=800")
    trainer = Trainer(cfg, tmp_path / "run")
    trainer.curriculum.stages[1].algo = {
        "steps_per_env": 200,
        "minibatch_size": 400,
        "sequence_length": 200,
    }
    result = trainer.run_training()
    assert result.stage >= 1 and trainer.ppo.settings["sequence_length"] == 200
    metrics = read_metrics(tmp_path / "run" / "metrics.csv")
    frames = sorted(f for f, _ in metrics["train/updates"])
    # 400-frame batches in stage 0, then 8 envs x 200 steps: 8 sequences, 2 per minibatch
    assert frames == [400, 800, 2400, 4000]
    updates = dict(metrics["train/updates"])
    assert [updates[f] for f in frames] == [2.0, 2.0, 4.0, 4.0]
    losses = dict(metrics["train/loss_objective"])
    assert all(math.isfinite(losses[f]) for f in frames)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_learner_off_the_cpu_acts_through_synced_cpu_copies(tmp_path, monkeypatch, workers):
    """The device plumbing, exercised on the CPU: with acting copies (what a CUDA learner
    gets), collection and evaluation use CPU networks that equal the learner after every
    update, and the run trains and checkpoints as without them."""
    from curriculum_rl.train import trainer as trainer_module

    require_pointmass()
    monkeypatch.setattr(trainer_module, "needs_acting_copies", lambda device: True)
    cfg = compose(["task=pointmass", *TINY, "total_frames=1600", f"collector.workers={workers}"])
    run = Trainer(cfg, tmp_path / "run")
    actor, critic = run.acting
    assert actor is not run.actor and critic is not run.critic
    assert actor.trunk.obs_norm is critic.trunk.obs_norm  # one normaliser, as the learner's
    result = run.run_training()
    assert result.frames == 1600
    for copy, learner in ((actor, run.actor), (critic, run.critic)):
        for key, value in learner.state_dict().items():
            assert torch.equal(copy.state_dict()[key], value.cpu()), key
    assert float(actor.trunk.obs_norm.count) > 1.0  # statistics reached the copies too


def test_the_learner_path_keeps_to_its_device_on_meta(tmp_path):
    """No hard-coded CPU tensors where the learner works: with the networks, the PPO loss and
    GAE on the ``meta`` device (shapes only, no data), the critic's bootstrap values, the
    advantages, the value targets, the actor's step and the normaliser's update all stay on
    it. (The update's minibatch loop cannot run on meta: its length-bucketed LSTM segments and
    TorchRL's loss read values, so that part is exercised with acting copies above.)"""
    from curriculum_rl.models.recurrent import build_networks
    from curriculum_rl.train.ppo import PPO

    require_pointmass()
    cfg = compose(["task=pointmass", *TINY, "total_frames=400"])
    run = Trainer(cfg, tmp_path / "run")
    seen = {}

    class Collected(Exception):
        pass

    def grab(batch):
        seen["batch"] = batch.clone()
        raise Collected

    run.ppo.compute_advantages = grab
    with pytest.raises(Collected):
        run.run_training()
    batch = seen["batch"]
    obs_dim, act_dim = batch["observation"].shape[-1], batch["action"].shape[-1]
    actor, critic = build_networks(cfg, obs_dim, act_dim)
    # TorchRL's ClipPPOLoss reads its coefficients' values when built: build it, then move.
    ppo = PPO(actor, critic, run.curriculum.algo_settings(run.base_algo))
    meta = torch.device("meta")
    for module in (actor, critic, ppo.loss, ppo.gae):
        module.to(meta)
    on_meta = batch.to(meta)
    ppo.compute_advantages(on_meta)
    for key in ("advantage", "value_target", ("next", "state_value")):
        assert on_meta.get(key).device == meta, key
    loc, scale, h, c = actor.step(
        on_meta["observation"][:, 0],
        on_meta["actor_h"][:, 0],
        on_meta["actor_c"][:, 0],
        on_meta["is_init"][:, 0],
    )
    assert {t.device for t in (loc, scale, h, c)} == {meta}
    actor.trunk.obs_norm.update(on_meta["observation"])
    assert actor.trunk.obs_norm.count.device == meta
