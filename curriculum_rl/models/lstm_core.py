"""The recurrent core of sequence mode: ``nn.LSTM`` or the fused C++ LSTM (``fused_lstm.cpp``).

PPO-LSTM trains on small minibatches (Table 2: one 32-step sequence). The fused core runs one
layer over a whole sequence in C++: the input projection as one matrix product, each step as one
loop (a register-blocked recurrent product, vectorised gate activations), and the weight
gradients as one product each over all steps, all through its own AVX-512-friendly kernel. It
gives ``nn.LSTM``'s outputs and gradients to float rounding (a test checks 1e-5) and runs
forward and backward faster than ``nn.LSTM``'s CPU path (oneDNN's RNN primitive) at these
sizes (``bench/update_components.py``; figures in ``bench/README.md``).

The core is built from source on first use with ``torch.utils.cpp_extension`` (a C++ compiler
and ninja; ~20-30 s once, then cached by PyTorch per source, flags and CPU).
``algo.recurrent_core`` picks it: ``auto`` (the default) uses it where it builds and the layer
qualifies and otherwise ``nn.LSTM``; ``fused`` insists on it (an error says why it cannot be
used); ``native`` is ``nn.LSTM`` always. It serves float32 CPU tensors of unidirectional,
batch-first layers with biases, no projection, no dropout between layers, and a hidden size
that is a multiple of 32.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import shutil
import threading
from pathlib import Path
from types import ModuleType

import torch
from torch import nn

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.schema import RECURRENT_CORES as CORES

log = logging.getLogger(__name__)

_SOURCE = Path(__file__).with_name("fused_lstm.cpp")
_BUILD_LOCK = threading.Lock()  # the actor's and the critic's update threads may both ask first


def _cpu_tag() -> str:
    """A short hash of the CPU's model and flags: the build uses -march=native, so a build cached
    on one CPU must not be loaded on another."""
    try:
        text = Path("/proc/cpuinfo").read_text()
        lines = [ln for ln in text.splitlines() if ln.startswith(("model name", "flags"))][:2]
    except OSError:
        import platform

        lines = [platform.machine(), platform.processor()]
    return hashlib.sha1("\n".join(lines).encode()).hexdigest()[:10]


def _ninja_on_path() -> None:
    """Put the ``ninja`` wheel's binary on PATH if no ninja is there (a venv run without
    activation)."""
    if shutil.which("ninja"):
        return
    try:
        import ninja  # the pip package
    except ImportError:
        return
    os.environ["PATH"] = ninja.BIN_DIR + os.pathsep + os.environ.get("PATH", "")


@functools.cache
def _load() -> tuple[ModuleType | None, str]:
    """The built extension, or ``None`` and why not."""
    try:
        from torch.utils import cpp_extension

        _ninja_on_path()
        if not cpp_extension.is_ninja_available():
            return None, "ninja is not installed (pip install ninja)"
        log.info("loading the fused LSTM core (built once per machine, ~20-30 s)")
        module = cpp_extension.load(
            f"curriculum_rl_fused_lstm_{_cpu_tag()}",
            [str(_SOURCE)],
            extra_cflags=["-O3", "-march=native"],
            verbose=False,
        )
        return module, ""
    except Exception as e:  # noqa: BLE001 (a compiler error, a missing compiler, ...)
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        return None, f"the C++ build failed: {first}"


def fused_core() -> ModuleType | None:
    """The fused LSTM extension, built on first call; ``None`` where it cannot be built (with
    one warning that says why)."""
    with _BUILD_LOCK:
        module, reason = _load()
    if module is None:
        _warn_once(reason)
    return module


@functools.cache
def _warn_once(reason: str) -> None:
    log.warning("the fused LSTM core is unavailable (%s); sequence mode uses nn.LSTM", reason)


def fused_core_unavailable() -> str:
    """Why :func:`fused_core` is ``None`` (empty where it is available)."""
    with _BUILD_LOCK:
        return _load()[1]


def check_core(core: str) -> None:
    """Refuse an unknown ``algo.recurrent_core``, and ``fused`` where it cannot be built."""
    if core not in CORES:
        raise ConfigError(f"algo.recurrent_core={core!r}; choices: {', '.join(CORES)}")
    if core == "fused" and fused_core() is None:
        raise ConfigError(
            f"algo.recurrent_core=fused, but the fused LSTM is unavailable: "
            f"{fused_core_unavailable()}. Use algo.recurrent_core=auto or native."
        )


class FusedLSTMLayer(torch.autograd.Function):
    """One LSTM layer over ``x [B, T, I]`` from ``(h0, c0) [B, H]``: ``(out, h_T, c_T)``."""

    @staticmethod
    def forward(ctx, x, h0, c0, w_ih, w_hh, bias):  # noqa: ANN001, ANN205
        ext = fused_core()
        out, xt, hs, cs, tcs, gates = ext.forward(
            x.contiguous(), h0.contiguous(), c0.contiguous(), w_ih.contiguous(),
            w_hh.contiguous(), bias.contiguous(),
        )  # fmt: skip
        ctx.save_for_backward(xt, w_ih, w_hh, hs, cs, tcs, gates)
        return out, hs[-1], cs[-1]

    @staticmethod
    def backward(ctx, d_out, d_h, d_c):  # noqa: ANN001, ANN205
        xt, w_ih, w_hh, hs, cs, tcs, gates = ctx.saved_tensors
        t, b, h = tcs.shape
        d_out = hs.new_zeros(b, t, h) if d_out is None else d_out
        d_h = hs.new_zeros(b, h) if d_h is None else d_h
        d_c = hs.new_zeros(b, h) if d_c is None else d_c
        input_grad = ctx.needs_input_grad[0]
        dx, dh0, dc0, dw_ih, dw_hh, dbias = fused_core().backward(
            d_out, d_h, d_c, xt, w_ih.contiguous(), w_hh.contiguous(), hs, cs, tcs, gates,
            input_grad,
        )  # fmt: skip
        return dx if input_grad else None, dh0, dc0, dw_ih, dw_hh, dbias


def fused_applies(lstm: nn.LSTM, x: torch.Tensor) -> bool:
    """Whether the fused core can run ``lstm`` on ``x`` (see the module docstring)."""
    return (
        x.device.type == "cpu"
        and x.dtype == torch.float32
        and lstm.batch_first
        and not lstm.bidirectional
        and lstm.bias
        and lstm.proj_size == 0
        and (lstm.dropout == 0.0 or not lstm.training or lstm.num_layers == 1)
        and lstm.hidden_size % 32 == 0
    )


def run_lstm(
    lstm: nn.LSTM, x: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor], core: str
) -> torch.Tensor:
    """``lstm(x, state)[0]`` through the chosen core (``state``: ``[layers, B, H]`` each)."""
    if core == "native" or not fused_applies(lstm, x) or fused_core() is None:
        if core == "fused" and not fused_applies(lstm, x):
            raise ConfigError(
                "algo.recurrent_core=fused serves float32 CPU LSTMs with a hidden size that is "
                "a multiple of 32; use algo.recurrent_core=auto"
            )
        return lstm(x, state)[0]
    h0, c0 = state
    out = x
    for k in range(lstm.num_layers):
        bias = getattr(lstm, f"bias_ih_l{k}") + getattr(lstm, f"bias_hh_l{k}")
        out, _, _ = FusedLSTMLayer.apply(
            out, h0[k], c0[k], getattr(lstm, f"weight_ih_l{k}"), getattr(lstm, f"weight_hh_l{k}"),
            bias,
        )  # fmt: skip
    return out
