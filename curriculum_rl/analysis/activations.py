"""Every layer's output of the LSTM policy at one step, recomputed from the actor's pieces.

:func:`policy_layers` runs ``RecurrentActor.step``'s operations one by one (the trunk's
normalisation and LSTM step, each hidden layer of the MLP, the mean head) so the recorder can
keep the intermediate outputs; :func:`verified_policy_layers` checks once, at the first step,
that the result equals ``actor.step`` bit for bit, so an architecture change cannot silently
record wrong activations.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import nn


def layer_names(actor: Any) -> list[str]:
    """Names of the per-layer fields :func:`policy_layers` returns for ``actor``."""
    hidden = sum(isinstance(m, nn.Linear) for m in actor.trunk.mlp)
    return ["lstm_h", "lstm_c", "lstm_out", *(f"layer_{i + 1}" for i in range(hidden))]


def policy_layers(
    actor: Any, obs: torch.Tensor, h: torch.Tensor, c: torch.Tensor, is_init: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
    """One step of ``actor`` (``RecurrentActor.step`` semantics) with every layer's output.

    Returns ``(loc, h_next, c_next, layers)``; ``loc`` equals ``actor.step(...)[0]`` (the same
    operations in the same order) and ``layers`` holds ``lstm_h``, ``lstm_c`` (``[N, layers*H]``),
    ``lstm_out`` and ``layer_<i>`` (the output of each hidden layer after its activation).
    """
    trunk = actor.trunk
    out, h_next, c_next = trunk.lstm_step(obs, h, c, is_init)
    n = obs.shape[0]
    layers = {
        "lstm_h": h_next.reshape(n, -1),
        "lstm_c": c_next.reshape(n, -1),
        "lstm_out": out,
    }
    x, modules, index = out, list(trunk.mlp), 0
    for i, module in enumerate(modules):
        x = module(x)
        ends_layer = i + 1 == len(modules) or isinstance(modules[i + 1], nn.Linear)
        if ends_layer and any(isinstance(m, nn.Linear) for m in modules[: i + 1]):
            index += 1
            layers[f"layer_{index}"] = x
    loc = actor.head.mean(x)
    return loc, h_next, c_next, layers


def verified_policy_layers(actor: Any) -> Callable[..., Any]:
    """:func:`policy_layers`, checked once against ``actor.step`` (raises if they differ)."""
    checked = False

    def forward(actor_: Any, obs: Any, h: Any, c: Any, is_init: Any) -> Any:
        nonlocal checked
        result = policy_layers(actor_, obs, h, c, is_init)
        if not checked:
            loc, _, h1, c1 = actor_.step(obs, h, c, is_init)
            if not (
                torch.equal(loc, result[0])
                and torch.equal(h1, result[1])
                and torch.equal(c1, result[2])
            ):
                raise RuntimeError(
                    "the per-layer recomputation of the policy differs from actor.step; "
                    "curriculum_rl.analysis.recorder.policy_layers must follow the actor's "
                    "architecture"
                )
            checked = True
        return result

    return forward
