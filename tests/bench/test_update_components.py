"""The update bench compares like with like: its variants compute the same thing as ours."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import torch

from curriculum_rl.train.ppo import PPO, explained_variance

BENCH = Path(__file__).resolve().parents[2] / "bench" / "update_components.py"


def _load_bench():
    spec = importlib.util.spec_from_file_location("update_components", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_lstm_variants_give_our_outputs_and_restore_ours():
    bench = _load_bench()
    batch, actor, critic = bench.make_batch(mean_length=8.0, seed=0)
    rows = batch[:4, :64]
    assert rows.get("is_init")[:, 1:].any()  # episodes start inside the rows
    ppo = PPO(actor, critic, {**bench.PPO_SETTINGS, "minibatch_size": 64, "sequence_length": 64})
    args = [rows.get(k) for k in ("observation", "actor_h", "actor_c", "is_init")]
    call_cost = bench.recurrent._CALL_COST
    with torch.no_grad():
        ours, _ = actor.sequence(*args)
        for name in ("one padded call", "per-step loop"):
            with bench.variant(name, ppo):
                theirs, _ = actor.sequence(*args)
            torch.testing.assert_close(theirs, ours, rtol=1e-5, atol=1e-5)
        again, _ = actor.sequence(*args)
    assert bench.recurrent._CALL_COST == call_cost
    torch.testing.assert_close(again, ours, rtol=0, atol=0)


def test_adam_variants_swap_the_optimizer_for_the_block_only():
    bench = _load_bench()
    batch, actor, critic = bench.make_batch(mean_length=21.0, seed=1)
    ppo = PPO(actor, critic, {**bench.PPO_SETTINGS, "minibatch_size": 32, "sequence_length": 32})
    fused = ppo.optimizer
    with bench.variant("Adam for-loop", ppo):
        assert ppo.optimizer is not fused
        assert ppo.optimizer.defaults["foreach"] is False
        stats = ppo.update(batch)
    assert ppo.optimizer is fused
    assert stats["train/updates"] == 16 * 128 // 32


def test_update_logs_the_batch_explained_variance_of_the_collected_values():
    bench = _load_bench()
    batch, actor, critic = bench.make_batch(mean_length=21.0, seed=2)
    value = batch.get("state_value")
    noise = torch.randn(value.shape, generator=torch.Generator().manual_seed(0))
    batch.set("value_target", value + 0.5 * noise)
    ppo = PPO(actor, critic, {**bench.PPO_SETTINGS, "minibatch_size": 32, "sequence_length": 32})
    stats = ppo.update(batch)
    target = batch.get("value_target")
    expected = 1 - (target - value).var(correction=0) / target.var(correction=0)
    assert abs(stats["train/explained_variance"] - float(expected)) < 1e-6
    assert stats["train/explained_variance"] < 0.99  # TorchRL's per-dim-0 value was always 1.0
    assert explained_variance(target, target) == 1.0
    assert abs(explained_variance(target.mean().expand_as(target), target)) < 1e-6
