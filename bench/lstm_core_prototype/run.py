"""A sequence-level LSTM core (C++, built on first use) against ``nn.LSTM``, forward + backward.

Issue 18's first lever: a recurrent core faster than ``nn.LSTM`` at PPO-LSTM's small
minibatches. ``fused_lstm.cpp`` runs one layer over a whole sequence: the input projection as
one matrix product, per step one matrix-vector product and ATen's vectorised activations, and
in the backward the three weight/input gradients as one matrix product each at the end. This
script builds it with ``torch.utils.cpp_extension`` (a C++ compiler and ninja; ~30 s the first
time, cached after), checks its gradients against ``nn.LSTM``'s and times actor + critic (two
LSTM 256 layers on 86 observations) at the issue's shapes, interleaved, median of ``--reps``.
It also times the two per-step matrix products alone, the floor of any per-step core built on
BLAS calls. One torch thread, as the trainer.

Usage::

    python bench/lstm_core_prototype/run.py [--reps 40]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import torch
from torch.utils.cpp_extension import load

OBS, HIDDEN = 86, 256
SHAPES = ((32, 1), (16, 2), (128, 8), (200, 16))  # (T, B)


def build():  # noqa: ANN201
    return load(
        "curriculum_rl_lstm_core_prototype",
        [str(Path(__file__).with_name("fused_lstm.cpp"))],
        extra_cflags=["-O3"],
    )


def core_function(ext):  # noqa: ANN001, ANN201
    class FusedLSTM(torch.autograd.Function):
        @staticmethod
        def forward(ctx, x, h0, c0, w_ih, w_hh, bias):  # noqa: ANN001, ANN205
            out, hs, cs, tcs, gates = ext.forward(x, h0, c0, w_ih, w_hh, bias)
            ctx.save_for_backward(x, w_ih, w_hh, hs, cs, tcs, gates)
            return out, hs[-1].clone(), cs[-1].clone()

        @staticmethod
        def backward(ctx, d_out, d_h, d_c):  # noqa: ANN001, ANN205
            x, w_ih, w_hh, hs, cs, tcs, gates = ctx.saved_tensors
            zeros = torch.zeros(x.shape[0], HIDDEN)
            d_out = torch.zeros(x.shape[0], x.shape[1], HIDDEN) if d_out is None else d_out
            d_h = zeros if d_h is None else d_h
            d_c = zeros if d_c is None else d_c
            return tuple(ext.backward(d_out, d_h, d_c, x, w_ih, w_hh, hs, cs, tcs, gates))

    return FusedLSTM.apply


def compare(fused, t: int, b: int, reps: int) -> tuple[float, float, float]:  # noqa: ANN001
    """``(nn.LSTM ms, core ms, max relative gradient error)`` for actor + critic at (t, b)."""
    torch.manual_seed(0)
    nets = [torch.nn.LSTM(OBS, HIDDEN, batch_first=True) for _ in range(2)]
    x = torch.randn(b, t, OBS, requires_grad=True)
    h0, c0 = 0.1 * torch.randn(1, b, HIDDEN), 0.1 * torch.randn(1, b, HIDDEN)

    def loss(out: torch.Tensor, h: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        return out.square().sum() + h.sum() + c.sum()

    def reference() -> None:
        sum(loss(out, h, c) for out, (h, c) in (net(x, (h0, c0)) for net in nets)).backward()

    def core() -> None:
        total = 0.0
        for net in nets:
            bias = net.bias_ih_l0 + net.bias_hh_l0
            total = total + loss(*fused(x, h0[0], c0[0], net.weight_ih_l0, net.weight_hh_l0, bias))
        total.backward()

    grads = []
    for fn in (reference, core):
        x.grad = None
        for net in nets:
            net.zero_grad(set_to_none=True)
        fn()
        grads.append([p.grad.clone() for net in nets for p in net.parameters()] + [x.grad.clone()])
    error = max(((a - g).abs().max() / a.abs().max()).item() for a, g in zip(*grads, strict=True))
    times: dict[str, list[float]] = {"reference": [], "core": []}
    for _ in range(reps):
        for name, fn in (("reference", reference), ("core", core)):
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return (
        statistics.median(times["reference"]) * 1e3,
        statistics.median(times["core"]) * 1e3,
        error,
    )


def matvec_floor(t: int, b: int, reps: int) -> float:
    """ms of the 2 x 2 x t per-step products (actor + critic, forward + backward) alone."""
    w = torch.randn(4 * HIDDEN, HIDDEN)
    h, g, dh = torch.randn(b, HIDDEN), torch.randn(b, 4 * HIDDEN), torch.empty(b, HIDDEN)
    samples = []
    for _ in range(reps):
        start = time.perf_counter()
        for _ in range(2 * t):
            g.addmm_(h, w.t())
            torch.mm(g, w, out=dh)
        samples.append(time.perf_counter() - start)
    return statistics.median(samples) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reps", type=int, default=40)
    args = parser.parse_args()
    torch.set_num_threads(1)
    fused = core_function(build())
    for t, b in SHAPES:
        ref, core, error = compare(fused, t, b, args.reps)
        floor = matvec_floor(t, b, max(5, args.reps // 4))
        print(
            f"recurrent core vs nn.LSTM at ({t}, {b}): {ref / core:.2f}x (fwd+bwd, actor+critic; "
            f"{core:.2f} vs {ref:.2f} ms; per-step products alone {floor:.2f} ms; "
            f"max relative gradient difference {error:.1e})"
        )
        if error > 1e-5:
            raise SystemExit(f"gradients differ by {error:.1e} at ({t}, {b})")


if __name__ == "__main__":
    main()
