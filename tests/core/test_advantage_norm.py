"""``algo.advantage_norm=sequence``: a minibatch of several sequences standardises each
sequence's advantages on its own, so its actor objective is the mean of the one-sequence
minibatches' objectives (what Table 2's 32-frame minibatches compute)."""

from __future__ import annotations

import copy
import importlib.util
from pathlib import Path

import pytest
import torch

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.models.policy import LOG_PROB_KEY
from curriculum_rl.train.ppo import PPO

BENCH = Path(__file__).resolve().parents[2] / "bench" / "update_components.py"


def _parts():
    spec = importlib.util.spec_from_file_location("update_components", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    batch, actor, critic = bench.make_batch(mean_length=12.0, seed=7, num_envs=4, steps_per_env=32)
    # Sequences with unlike advantage scales and offsets: normalising them together differs.
    adv = batch.get("advantage")
    adv *= torch.tensor([0.5, 1.0, 2.0, 4.0]).reshape(4, 1, 1)
    adv += torch.tensor([-1.0, 0.0, 1.0, 3.0]).reshape(4, 1, 1)
    settings = {**bench.PPO_SETTINGS, "minibatch_size": 128, "sequence_length": 32}
    return batch, actor, critic, settings


def _objective(ppo: PPO, minibatch) -> torch.Tensor:  # noqa: ANN001
    return ppo.loss(minibatch.clone())["loss_objective"].detach()


def test_sequence_norm_is_the_mean_of_one_sequence_minibatches():
    batch, actor, critic, settings = _parts()
    # Collection-time log-probs differ from the current policy's, so the objective is not
    # only the advantages' mean (0 after any standardisation).
    log_prob = batch.get(LOG_PROB_KEY)
    batch.set(LOG_PROB_KEY, log_prob - 0.3 * torch.rand(log_prob.shape))
    per_sequence = PPO(copy.deepcopy(actor), copy.deepcopy(critic), settings)
    together = PPO(
        copy.deepcopy(actor), copy.deepcopy(critic), {**settings, "advantage_norm": "sequence"}
    )
    singles = torch.stack([_objective(per_sequence, batch[i : i + 1]) for i in range(4)])
    sequence = _objective(together, batch)
    torch.testing.assert_close(sequence, singles.mean(), rtol=1e-5, atol=1e-6)
    minibatch = _objective(per_sequence, batch)  # one normalisation over all 128 frames
    assert not torch.allclose(minibatch, singles.mean(), rtol=1e-3, atol=1e-4)


def test_a_stage_may_switch_the_scope():
    batch, actor, critic, settings = _parts()
    ppo = PPO(copy.deepcopy(actor), copy.deepcopy(critic), settings)
    assert ppo.loss.normalize_advantage_exclude_dims == ()
    ppo.apply_settings({"advantage_norm": "sequence"})
    assert ppo.loss.normalize_advantage_exclude_dims == (0,)
    with pytest.raises(ConfigError, match=r"algo.advantage_norm='frames'; choices: minibatch"):
        ppo.apply_settings({"advantage_norm": "frames"})


def test_the_run_config_checks_the_choice_before_any_work():
    from curriculum_rl.config.validate import validate_config
    from tests.helpers import compose, require_pointmass

    require_pointmass()
    assert compose(["task=pointmass"]).algo.advantage_norm == "minibatch"
    with pytest.raises(ConfigError, match=r"algo.advantage_norm='frames'; choices: minibatch, seq"):
        validate_config(compose(["task=pointmass", "algo.advantage_norm=frames"]))
