"""LSTM actor/critic: sequence mode equals step mode even across episode starts; normalisers."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from curriculum_rl.models.normalization import RewardScaler, RunningMeanStd
from curriculum_rl.models.policy import LOG_PROB_KEY, SequenceCritic, loss_actor
from curriculum_rl.models.recurrent import (
    RecurrentActor,
    RecurrentCritic,
    RecurrentTrunk,
    gaussian_log_prob,
    length_buckets,
    segment_layout,
)


def test_segment_layout_cuts_rows_at_episode_starts():
    is_init = torch.tensor([[False, False, True, False], [True, False, False, True]])
    segment, position, starts = segment_layout(is_init)
    assert segment.tolist() == [0, 0, 1, 1, 2, 2, 2, 3]
    assert position.tolist() == [0, 1, 0, 1, 0, 1, 2, 0]
    assert starts.tolist() == [0, 2, 4, 7]


def test_length_buckets_cover_every_segment_once_and_split_only_when_it_pays():
    lengths = torch.tensor([128, 3, 120, 5, 60, 2, 125, 64])
    buckets = length_buckets(lengths)
    assert sorted(torch.cat(buckets).tolist()) == list(range(8))
    assert len(buckets) > 1 and {0, 2, 6} <= set(buckets[0].tolist())  # the long ones together
    assert {1, 3, 5} <= set(buckets[-1].tolist())  # and the short ones apart
    assert len(length_buckets(torch.tensor([30, 31, 32]))) == 1  # splitting would not pay


def rollout_step_by_step(actor, critic, obs, is_init):
    """Run step mode through [B, T] data, storing the input state of every step."""
    b, t, _ = obs.shape
    h = torch.randn(b, *actor.trunk.state_shape)  # stale state a reset must discard
    c = torch.randn_like(h)
    ch, cc = torch.randn_like(h), torch.randn_like(h)
    out = {k: [] for k in ("loc", "scale", "value", "h", "c", "ch", "cc", "action")}
    for k in range(t):
        out["h"].append(h), out["c"].append(c), out["ch"].append(ch), out["cc"].append(cc)
        loc, scale, h, c = actor.step(obs[:, k], h, c, is_init[:, k])
        value, ch, cc = critic.step(obs[:, k], ch, cc, is_init[:, k])
        out["loc"].append(loc), out["scale"].append(scale), out["value"].append(value)
        out["action"].append(loc + scale * torch.randn_like(loc))
    return {k: torch.stack(v, 1) for k, v in out.items()}


@pytest.fixture
def nets():
    torch.manual_seed(0)
    norm = RunningMeanStd(5)
    norm.update(torch.randn(100, 5) * 3 + 1)
    actor = RecurrentActor(norm, 5, 3, lstm_hidden=16, mlp_hidden=(16, 16), log_std_init=-1.0)
    critic = RecurrentCritic(norm, 5, lstm_hidden=16, mlp_hidden=(16,))
    return actor, critic


@pytest.mark.parametrize(
    ("b", "t", "reset_p"), [(4, 23, 0.0), (4, 23, 0.15), (4, 23, 0.5), (8, 96, 0.05)]
)  # the last needs several buckets
def test_sequence_mode_matches_step_mode_across_resets(nets, b, t, reset_p):
    actor, critic = nets
    obs = torch.randn(b, t, 5)
    is_init = torch.rand(b, t, 1) < reset_p  # episodes end inside the sub-trajectories
    is_init[0, 0] = True
    with torch.no_grad():
        ref = rollout_step_by_step(actor, critic, obs, is_init)
        loc, scale = actor.sequence(obs, ref["h"], ref["c"], is_init)
        value = critic.sequence(obs, ref["ch"], ref["cc"], is_init)
    torch.testing.assert_close(loc, ref["loc"], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(value, ref["value"], atol=1e-5, rtol=1e-5)
    lp_seq = gaussian_log_prob(ref["action"], loc, scale)
    lp_step = gaussian_log_prob(ref["action"], ref["loc"], ref["scale"])
    torch.testing.assert_close(lp_seq, lp_step, atol=1e-4, rtol=1e-5)


def test_clip_ppo_loss_sees_ratio_one_on_fresh_data(nets):
    """Through TorchRL's ClipPPOLoss, recurrent-mode log-probs equal the collected ones."""
    from tensordict import TensorDict
    from torchrl.objectives import ClipPPOLoss

    actor, critic = nets
    b, t = 3, 17
    obs = torch.randn(b, t, 5)
    is_init = torch.rand(b, t, 1) < 0.2
    with torch.no_grad():
        ref = rollout_step_by_step(actor, critic, obs, is_init)
    data = TensorDict(
        {
            "observation": obs,
            "is_init": is_init,
            "actor_h": ref["h"],
            "actor_c": ref["c"],
            "critic_h": ref["ch"],
            "critic_c": ref["cc"],
            "action": ref["action"],
            LOG_PROB_KEY: gaussian_log_prob(ref["action"], ref["loc"], ref["scale"]),
            "advantage": torch.randn(b, t, 1),
            "value_target": torch.randn(b, t, 1),
            "state_value": ref["value"],
        },
        batch_size=[b, t],
    )
    loss = ClipPPOLoss(
        loss_actor(actor),
        SequenceCritic(critic),
        clip_epsilon=0.2,
        functional=False,
        loss_critic_type="l2",
    )
    loss.set_keys(sample_log_prob=LOG_PROB_KEY)
    out = loss(data)
    assert float(out["clip_fraction"]) == 0.0
    assert float(out["max_ratio"]) == pytest.approx(1.0, abs=1e-4)
    out["loss_objective"].backward()
    assert (
        actor.head.mean.weight.grad is not None and actor.trunk.lstm.weight_ih_l0.grad is not None
    )


def test_gaussian_log_prob_matches_torch():
    loc, scale, x = torch.randn(7, 3), torch.rand(7, 3) + 0.1, torch.randn(7, 3)
    expected = torch.distributions.Normal(loc, scale).log_prob(x).sum(-1)
    torch.testing.assert_close(gaussian_log_prob(x, loc, scale), expected)


def test_running_mean_std_merges_batches_exactly():
    rng = np.random.default_rng(0)
    chunks = [rng.normal(2.0, 3.0, size=(n, 4)) for n in (10, 1, 50, 7)]
    stats = RunningMeanStd(4)
    for chunk in chunks:
        stats.update(torch.from_numpy(chunk))
    data = np.concatenate(chunks)
    np.testing.assert_allclose(stats.mean.numpy(), data.mean(0), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(stats.var.numpy(), data.var(0), rtol=1e-3)
    normed = stats.normalize(torch.from_numpy(data).float())
    assert abs(float(normed.mean())) < 1e-3 and float(normed.std()) == pytest.approx(1, abs=0.02)
    clone = RunningMeanStd(4)
    clone.load_state_dict(stats.state_dict())
    torch.testing.assert_close(clone.normalize(normed), stats.normalize(normed))


def test_reward_scaler_follows_the_discounted_return():
    scaler = RewardScaler(2, gamma=0.5)
    reward = torch.tensor([[1.0, 1.0, 1.0], [2.0, 0.0, 0.0]])
    done = torch.tensor([[False, True, False], [False, False, False]])
    scaled = scaler.scale_batch(reward, done)
    # returns: env0 1, 1.5 (then reset), 1; env1 2, 1, 0.5; each step divides by the running std
    returns = [[1.0, 2.0], [1.5, 1.0], [1.0, 0.5]]
    ref = RunningMeanStd(())
    for t in range(3):
        ref.update(torch.tensor(returns[t], dtype=torch.float64))
        std = float((ref.var + 1e-8).sqrt())
        torch.testing.assert_close(scaled[:, t], reward[:, t] / std)


@pytest.mark.parametrize("layers", [1, 2])
def test_step_mode_lstm_cells_equal_one_nn_lstm_step(layers):
    torch.manual_seed(0)
    trunk = RecurrentTrunk(RunningMeanStd(5), 5, 16, (8,), lstm_layers=layers)
    obs, h, c = torch.randn(4, 5), torch.randn(4, layers, 16), torch.randn(4, layers, 16)
    is_init = torch.tensor([False, True, False, False])
    out, h1, c1 = trunk.lstm_step(obs, h, c, is_init)
    keep = (~is_init).to(h.dtype).view(-1, 1, 1)
    state = tuple((s * keep).transpose(0, 1).contiguous() for s in (h, c))
    ref, (ref_h, ref_c) = trunk.lstm(trunk.obs_norm.normalize(obs).unsqueeze(1), state)
    torch.testing.assert_close(out, ref[:, 0], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(h1, ref_h.transpose(0, 1), rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(c1, ref_c.transpose(0, 1), rtol=1e-5, atol=1e-6)


def test_action_mean_init_sets_the_initial_mean() -> None:
    """``algo.action_mean_init`` is the bias of the mean layer; 0 keeps PyTorch's initialisation."""
    from curriculum_rl.models.recurrent import build_networks
    from tests.helpers import compose

    relaxed, _ = build_networks(compose(["task=pointmass", "algo.action_mean_init=-1"]), 5, 3)
    assert torch.equal(relaxed.head.mean.bias, torch.full((3,), -1.0))
    default, _ = build_networks(compose(["task=pointmass"]), 5, 3)
    assert not torch.equal(default.head.mean.bias, torch.zeros(3))
