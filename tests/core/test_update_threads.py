"""The two-thread PPO update (critic beside actor) computes exactly what the one-thread one does."""

from __future__ import annotations

import copy
import importlib.util
from pathlib import Path

import pytest
import torch

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.train.ppo import PPO, TrainingDivergedError

BENCH = Path(__file__).resolve().parents[2] / "bench" / "update_components.py"


def _make_batch(seed: int):
    spec = importlib.util.spec_from_file_location("update_components", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    batch, actor, critic = bench.make_batch(mean_length=12.0, seed=seed)
    settings = {**bench.PPO_SETTINGS, "lr": 3e-4, "minibatch_size": 64, "sequence_length": 32}
    return batch, actor, critic, settings


def _updated(batch, actor, critic, settings, threads: int):
    actor, critic = copy.deepcopy(actor), copy.deepcopy(critic)
    ppo = PPO(actor, critic, {**settings, "update_threads": threads, "epochs": 2})
    torch.manual_seed(5)  # the minibatch order
    stats = ppo.update(batch.clone())
    return ppo, stats


def test_two_threads_give_the_same_parameters_and_statistics_as_one():
    batch, actor, critic, settings = _make_batch(seed=3)
    one, stats_one = _updated(batch, actor, critic, settings, 1)
    two, stats_two = _updated(batch, actor, critic, settings, 2)
    assert stats_two["train/updates"] == 2 * 16 * 128 // 64
    for (name, a), (_, b) in zip(
        [*one.actor.named_parameters(), *one.critic.named_parameters()],
        [*two.actor.named_parameters(), *two.critic.named_parameters()],
        strict=True,
    ):
        torch.testing.assert_close(b, a, rtol=0, atol=0, msg=name)
    # The parameters moved: the comparison is not between two untouched copies.
    assert not torch.equal(one.actor.head.mean.weight, actor.head.mean.weight)
    assert not torch.equal(one.critic.value.weight, critic.value.weight)
    for key in ("loss_objective", "loss_critic", "loss_entropy", "clip_fraction", "grad_norm"):
        assert stats_two[f"train/{key}"] == pytest.approx(stats_one[f"train/{key}"], abs=0, rel=0)


def test_a_non_finite_loss_stops_the_two_thread_update_before_any_step():
    batch, actor, critic, settings = _make_batch(seed=4)
    target = batch.get("value_target").clone()
    target[0, 0] = float("nan")
    batch.set("value_target", target)  # only the critic's term sees it
    ppo = PPO(copy.deepcopy(actor), copy.deepcopy(critic), {**settings, "update_threads": 2})
    with pytest.raises(TrainingDivergedError, match="non-finite PPO loss"):
        ppo.update(batch)
    # No step applied the NaN's gradients, and the critic's thread serves the next update.
    assert all(torch.isfinite(p).all() for p in ppo.parameters)
    target[0, 0] = 0.0
    batch.set("value_target", target)
    assert ppo.update(batch)["train/updates"] == 16 * 128 // 64  # one epoch


def test_update_threads_must_be_one_or_two():
    batch, actor, critic, settings = _make_batch(seed=5)
    with pytest.raises(ConfigError, match=r"algo.update_threads=3; choices: 1, 2"):
        PPO(actor, critic, {**settings, "update_threads": 3})


def test_the_run_config_defaults_to_two_and_refuses_other_counts_before_any_work():
    from curriculum_rl.config.validate import validate_config
    from tests.helpers import compose, require_pointmass

    require_pointmass()
    assert compose(["task=pointmass"]).algo.update_threads == 2
    with pytest.raises(ConfigError, match=r"algo.update_threads=3 is out of range"):
        validate_config(compose(["task=pointmass", "algo.update_threads=3"]))
    # At 0 TorchRL's loss has no critic term, which neither update path could train.
    with pytest.raises(ConfigError, match=r"algo.critic_coeff=0.0 is out of range"):
        validate_config(compose(["task=pointmass", "algo.critic_coeff=0"]))
