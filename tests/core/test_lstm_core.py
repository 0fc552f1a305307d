"""The fused C++ LSTM core against nn.LSTM: outputs and gradients, through sequence mode too."""

from __future__ import annotations

import copy

import pytest
import torch

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.models import lstm_core
from curriculum_rl.models.lstm_core import FusedLSTMLayer, check_core, run_lstm
from curriculum_rl.models.normalization import RunningMeanStd
from curriculum_rl.models.recurrent import RecurrentTrunk

needs_core = pytest.mark.skipif(
    lstm_core.fused_core() is None,
    reason=f"the fused LSTM core cannot be built here: {lstm_core.fused_core_unavailable()}",
)


def relative_error(a: torch.Tensor, b: torch.Tensor) -> float:
    a, b = a.detach(), b.detach()
    return float((a - b).abs().max() / a.abs().max().clamp_min(1e-30))


@needs_core
@pytest.mark.parametrize(
    ("t", "b", "hidden"),
    [(32, 1, 256), (16, 3, 64), (7, 8, 32), (5, 17, 96), (6, 1, 96), (4, 5, 160)],
)
def test_layer_equals_nn_lstm_outputs_and_gradients(t: int, b: int, hidden: int) -> None:
    torch.manual_seed(0)
    lstm = torch.nn.LSTM(23, hidden, batch_first=True)
    x = torch.randn(b, t, 23, requires_grad=True)
    h0, c0 = torch.randn(1, b, hidden), torch.randn(1, b, hidden)
    h0.requires_grad_(True)
    c0.requires_grad_(True)
    weights = [torch.randn(b, t, hidden), torch.randn(b, hidden), torch.randn(b, hidden)]

    def grads(run):  # noqa: ANN001, ANN202
        for p in (x, h0, c0, *lstm.parameters()):
            p.grad = None
        out, h, c = run()
        loss = (out * weights[0]).sum() + (h * weights[1]).sum() + (c * weights[2]).sum()
        loss.backward()
        return [out, h, c, x.grad, h0.grad, c0.grad] + [p.grad for p in lstm.parameters()]

    def native():  # noqa: ANN202
        out, (h, c) = lstm(x, (h0, c0))
        return out, h[0], c[0]

    def fused():  # noqa: ANN202
        bias = lstm.bias_ih_l0 + lstm.bias_hh_l0
        return FusedLSTMLayer.apply(x, h0[0], c0[0], lstm.weight_ih_l0, lstm.weight_hh_l0, bias)

    expected, got = grads(native), grads(fused)
    names = ["out", "h", "c", "dx", "dh0", "dc0", "dw_ih", "dw_hh", "db_ih", "db_hh"]
    for name, e, g in zip(names, expected, got, strict=True):
        assert relative_error(e, g) < 1e-5, name


@needs_core
def test_layer_propagates_nan() -> None:
    lstm = torch.nn.LSTM(4, 32, batch_first=True)
    x = torch.randn(1, 3, 4)
    x[0, 1, 2] = float("nan")
    out = run_lstm(lstm, x, (torch.zeros(1, 1, 32), torch.zeros(1, 1, 32)), "fused")
    assert not out[0, 0].isnan().any() and out[0, 1:].isnan().all()


def trunk_pair(layers: int) -> tuple[RecurrentTrunk, RecurrentTrunk]:
    torch.manual_seed(1)
    norm = RunningMeanStd(11, clip=10.0)
    norm.update(torch.randn(64, 11))
    native = RecurrentTrunk(norm, 11, 64, (32,), lstm_layers=layers)
    fused = copy.deepcopy(native)
    native.core, fused.core = "native", "fused"
    return native, fused


@needs_core
@pytest.mark.parametrize("layers", [1, 2])
@pytest.mark.parametrize("episode_starts", [False, True])
def test_sequence_mode_equals_native(layers: int, episode_starts: bool) -> None:
    """Both the plain call and the length buckets (episodes starting inside the rows)."""
    native, fused = trunk_pair(layers)
    g = torch.Generator().manual_seed(2)
    b, t = 6, 20
    obs = torch.randn(b, t, 11, generator=g)
    h = torch.randn(b, t, layers, 64, generator=g)
    c = torch.randn(b, t, layers, 64, generator=g)
    is_init = torch.zeros(b, t, dtype=torch.bool)
    if episode_starts:
        is_init[1, 5] = is_init[3, 11] = is_init[3, 17] = is_init[0, 0] = True
    results = []
    for trunk in (native, fused):
        trunk.zero_grad(set_to_none=True)
        features = trunk.sequence(obs, h, c, is_init)
        features.square().sum().backward()
        results.append([features] + [p.grad for p in trunk.parameters()])
    for e, got in zip(*results, strict=True):
        assert relative_error(e, got) < 1e-5


def test_core_choices_are_checked() -> None:
    with pytest.raises(ConfigError, match=r"algo.recurrent_core='fast'; choices: auto, fused"):
        check_core("fast")
    check_core("native")
    check_core("auto")


def test_native_core_is_nn_lstm_exactly() -> None:
    native, other = trunk_pair(1)
    other.core = "native"
    obs, h = torch.randn(2, 9, 11), torch.zeros(2, 9, 1, 64)
    is_init = torch.zeros(2, 9, dtype=torch.bool)
    out, (_, _) = native.lstm(native.obs_norm.normalize(obs), (h[:, 0].transpose(0, 1),) * 2)
    assert torch.equal(native.mlp(out), other.sequence(obs, h, h, is_init))


def test_auto_falls_back_to_nn_lstm_where_the_core_is_unavailable(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(lstm_core, "_load", lambda: (None, "no compiler (test)"))
    native, auto = trunk_pair(1)
    auto.core = "auto"
    obs, h = torch.randn(2, 9, 11), torch.randn(2, 9, 1, 64)
    is_init = torch.zeros(2, 9, dtype=torch.bool)
    assert torch.equal(native.sequence(obs, h, h, is_init), auto.sequence(obs, h, h, is_init))
    with pytest.raises(ConfigError, match="fused LSTM is unavailable: no compiler"):
        check_core("fused")


def test_fused_refuses_a_layer_it_cannot_serve() -> None:
    lstm = torch.nn.LSTM(4, 20, batch_first=True)  # hidden size not a multiple of 32
    state = (torch.zeros(1, 1, 20), torch.zeros(1, 1, 20))
    with pytest.raises(ConfigError, match="multiple of 32"):
        run_lstm(lstm, torch.randn(1, 3, 4), state, "fused")
    assert run_lstm(lstm, torch.randn(1, 3, 4), state, "auto").shape == (1, 3, 20)
