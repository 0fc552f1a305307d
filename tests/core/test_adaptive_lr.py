"""``algo.target_kl``: the learning rate follows each batch's KL within ``[lr_min, lr]``, and a
checkpoint carries the adapted rate."""

from __future__ import annotations

import copy
import importlib.util
from pathlib import Path

import pytest

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.train.ppo import PPO

BENCH = Path(__file__).resolve().parents[2] / "bench" / "update_components.py"


@pytest.fixture(scope="module")
def parts():
    spec = importlib.util.spec_from_file_location("update_components", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    batch, actor, critic = bench.make_batch(mean_length=12.0, seed=2)
    settings = {
        **bench.PPO_SETTINGS,
        "lr": 3e-4,
        "minibatch_size": 256,
        "sequence_length": 32,
        "epochs": 1,
        "update_threads": 1,
    }
    return batch, actor, critic, settings


def _ppo(parts, **settings) -> tuple[PPO, object]:
    batch, actor, critic, base = parts
    return PPO(copy.deepcopy(actor), copy.deepcopy(critic), {**base, **settings}), batch


def _lrs(ppo: PPO) -> set[float]:
    return {group["lr"] for group in ppo.optimizer.param_groups}


def test_without_target_kl_the_rate_stays_constant(parts):
    ppo, batch = _ppo(parts)
    for _ in range(2):
        stats = ppo.update(batch.clone())
        assert stats["train/lr"] == 3e-4
    assert _lrs(ppo) == {3e-4}


def test_a_kl_above_twice_the_target_divides_the_rate_by_1_5_down_to_lr_min(parts):
    ppo, batch = _ppo(parts, target_kl=1e-12, lr_min=1e-4)
    logged = [ppo.update(batch.clone())["train/lr"] for _ in range(4)]
    # Each batch is logged with the rate it was trained at; the floor holds.
    assert logged == pytest.approx([3e-4, 2e-4, 1.3333e-4, 1e-4], rel=1e-4)
    assert _lrs(ppo) == {1e-4}


def test_a_kl_under_half_the_target_raises_the_rate_up_to_lr(parts):
    ppo, batch = _ppo(parts, target_kl=1e-12, lr_min=1e-5)
    for _ in range(3):
        ppo.update(batch.clone())
    assert ppo.lr == pytest.approx(3e-4 / 1.5**3)
    ppo.apply_settings({"target_kl": 1e6})  # the same configured rate: the adapted one stays
    assert ppo.lr == pytest.approx(3e-4 / 1.5**3)
    logged = [ppo.update(batch.clone())["train/lr"] for _ in range(4)]
    assert logged == pytest.approx([3e-4 / 1.5**3, 3e-4 / 1.5**2, 3e-4 / 1.5, 3e-4])
    assert ppo.lr == pytest.approx(3e-4)  # capped at the configured rate


def test_a_kl_inside_the_band_keeps_the_rate(parts):
    ppo, batch = _ppo(parts)
    kl = ppo.update(batch.clone())["train/kl_approx"]
    assert kl > 0
    ppo, batch = _ppo(parts, target_kl=kl)  # the same first batch: its KL is the target
    ppo.update(batch.clone())
    assert ppo.lr == 3e-4


def test_a_stage_that_sets_another_rate_starts_the_adaptation_there(parts):
    ppo, batch = _ppo(parts, target_kl=1e-12)
    ppo.update(batch.clone())
    assert ppo.lr == pytest.approx(2e-4)
    ppo.apply_settings({"lr": 5e-5})
    assert _lrs(ppo) == {5e-5}


def test_a_stage_that_turns_target_kl_off_returns_to_the_configured_rate(parts):
    ppo, batch = _ppo(parts, target_kl=1e-12)
    ppo.update(batch.clone())
    assert ppo.lr == pytest.approx(2e-4)
    ppo.apply_settings({"target_kl": None})
    assert ppo.lr == 3e-4 and _lrs(ppo) == {3e-4}


def test_a_checkpoint_carries_the_adapted_rate(parts):
    ppo, batch = _ppo(parts, target_kl=1e-12)
    ppo.update(batch.clone())
    state = copy.deepcopy(ppo.state_dict())
    resumed, _ = _ppo(parts, target_kl=1e-12)
    resumed.load_state_dict(state)
    assert resumed.lr == pytest.approx(2e-4) and _lrs(resumed) == {resumed.lr}
    # Without target_kl the configured rate wins, as before.
    constant, _ = _ppo(parts)
    constant.load_state_dict(state)
    assert constant.lr == 3e-4 and _lrs(constant) == {3e-4}
    # A lower configured rate on resume bounds the saved one.
    lower, _ = _ppo(parts, target_kl=1e-12, lr=1e-4)
    lower.load_state_dict(state)
    assert lower.lr == pytest.approx(1e-4)


def test_target_kl_and_lr_min_are_checked_before_any_work():
    from curriculum_rl.config.validate import validate_config
    from tests.helpers import compose, require_pointmass

    require_pointmass()
    with pytest.raises(ConfigError, match=r"algo.target_kl=0.0 is out of range"):
        validate_config(compose(["task=pointmass", "algo.target_kl=0"]))
    with pytest.raises(ConfigError, match=r"algo.lr_min=0.01 is above algo.lr"):
        validate_config(compose(["task=pointmass", "algo.target_kl=0.1", "algo.lr_min=0.01"]))
    validate_config(compose(["task=pointmass", "algo.target_kl=0.1"]))
    assert compose(["task=pointmass"]).algo.target_kl is None
