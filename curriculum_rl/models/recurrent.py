"""LSTM actor and LSTM critic (separate networks), in step and sequence mode.

Architecture (the reference's, SB3-contrib ``RecurrentPPO`` with ``enable_critic_lstm``):
observation → running normalisation → LSTM(H) → MLP (ReLU) → Gaussian mean with a
state-independent log-std (actor) or a scalar value (critic).

Two ways to run the same weights:

* **step mode** ``step(obs [B, D], h, c, is_init [B])`` — one control step for B envs; the state
  is zeroed where ``is_init`` before it is used. Collection and evaluation use it.
* **sequence mode** ``sequence(obs [B, T, D], h0, c0 [B, T, ...], is_init [B, T])`` — whole
  sub-trajectories in **one** ``nn.LSTM`` call, even when episodes end inside them: each row is
  cut at its episode starts into segments, the segments are packed side by side (padded at the
  end, which an LSTM never sees backwards), run together, and scattered back. A segment starts
  from the state stored at collection time at its first step (zeros at an episode start). The
  result equals step mode exactly, which a test checks on log-probabilities.

Recurrent states are stored per env as ``[num_layers, H]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from curriculum_rl.models.normalization import RunningMeanStd


def mlp(in_features: int, hidden: Sequence[int], activation: type[nn.Module] = nn.ReLU) -> nn.Module:
    """Linear layers with an activation after each (empty ``hidden`` -> identity)."""
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_features, width), activation()]
        in_features = width
    return nn.Sequential(*layers)


def segment_layout(is_init: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, int]:
    """Where each step of ``[B, T]`` rows goes when rows are cut at episode starts.

    Returns ``(segment, position, starts, max_len)``: for every flattened step its segment index
    and position inside the segment, the flat indices of the segments' first steps, and the
    longest segment's length.
    """
    b, t = is_init.shape
    start = is_init.clone()
    start[:, 0] = True
    flat_start = start.reshape(-1)
    segment = flat_start.cumsum(0) - 1
    starts = flat_start.nonzero().squeeze(-1)
    position = torch.arange(b * t, device=is_init.device) - starts[segment]
    lengths = torch.diff(starts, append=torch.tensor([b * t], device=is_init.device))
    return segment, position, starts, int(lengths.max())


class RecurrentTrunk(nn.Module):
    """Normalise → LSTM → MLP; the shared body of the actor and the critic networks."""

    def __init__(
        self,
        obs_norm: RunningMeanStd,
        obs_dim: int,
        lstm_hidden: int,
        mlp_hidden: Sequence[int],
        lstm_layers: int = 1,
    ) -> None:
        super().__init__()
        self.obs_norm = obs_norm
        self.lstm = nn.LSTM(obs_dim, lstm_hidden, num_layers=lstm_layers, batch_first=True)
        self.mlp = mlp(lstm_hidden, mlp_hidden)
        self.out_features = mlp_hidden[-1] if mlp_hidden else lstm_hidden
        self.state_shape = (lstm_layers, lstm_hidden)

    def step(
        self, obs: torch.Tensor, h: torch.Tensor, c: torch.Tensor, is_init: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """One step for ``[B]`` envs: returns ``(features, lstm_out, h_next, c_next)``."""
        keep = (~is_init.reshape(-1, 1, 1)).to(h.dtype)
        h0 = (h * keep).transpose(0, 1).contiguous()
        c0 = (c * keep).transpose(0, 1).contiguous()
        out, (h1, c1) = self.lstm(self.obs_norm.normalize(obs).unsqueeze(1), (h0, c0))
        out = out.squeeze(1)
        return self.mlp(out), out, h1.transpose(0, 1), c1.transpose(0, 1)

    def sequence(
        self, obs: torch.Tensor, h: torch.Tensor, c: torch.Tensor, is_init: torch.Tensor
    ) -> torch.Tensor:
        """Features for ``[B, T]`` steps; ``h``/``c`` are the states stored at every step."""
        b, t = obs.shape[:2]
        is_init = is_init.reshape(b, t)
        segment, position, starts, max_len = segment_layout(is_init)
        n_seg = starts.shape[0]
        x = self.obs_norm.normalize(obs).reshape(b * t, -1)
        packed = x.new_zeros(n_seg, max_len, x.shape[-1])
        packed[segment, position] = x
        keep = (~is_init.reshape(-1)[starts]).to(h.dtype).view(-1, 1, 1)
        h0 = (h.reshape(b * t, *h.shape[2:])[starts] * keep).transpose(0, 1).contiguous()
        c0 = (c.reshape(b * t, *c.shape[2:])[starts] * keep).transpose(0, 1).contiguous()
        out, _ = self.lstm(packed, (h0, c0))
        out = out[segment, position].reshape(b, t, -1)
        return self.mlp(out)


class GaussianHead(nn.Module):
    """Mean from features and a state-independent log-std (one per action)."""

    def __init__(self, in_features: int, action_dim: int, log_std_init: float) -> None:
        super().__init__()
        self.mean = nn.Linear(in_features, action_dim)
        self.log_std = nn.Parameter(torch.full((action_dim,), float(log_std_init)))

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.mean(features)
        return loc, self.log_std.exp().expand_as(loc)


class RecurrentActor(nn.Module):
    """LSTM Gaussian policy (``loc``, ``scale``) with its own recurrent state."""

    def __init__(
        self,
        obs_norm: RunningMeanStd,
        obs_dim: int,
        action_dim: int,
        lstm_hidden: int = 256,
        mlp_hidden: Sequence[int] = (256, 256),
        log_std_init: float = -2.0,
        lstm_layers: int = 1,
    ) -> None:
        super().__init__()
        self.trunk = RecurrentTrunk(obs_norm, obs_dim, lstm_hidden, mlp_hidden, lstm_layers)
        self.head = GaussianHead(self.trunk.out_features, action_dim, log_std_init)

    def step(self, obs, h, c, is_init):  # noqa: ANN001, ANN201 (documented in RecurrentTrunk)
        """One step: ``(loc, scale, h_next, c_next)``."""
        features, _, h1, c1 = self.trunk.step(obs, h, c, is_init)
        loc, scale = self.head(features)
        return loc, scale, h1, c1

    def sequence(self, obs, h, c, is_init):  # noqa: ANN001, ANN201
        """Whole sub-trajectories: ``(loc, scale)`` of shape ``[B, T, A]``."""
        return self.head(self.trunk.sequence(obs, h, c, is_init))


class RecurrentCritic(nn.Module):
    """LSTM state-value network with its own recurrent state."""

    def __init__(
        self,
        obs_norm: RunningMeanStd,
        obs_dim: int,
        lstm_hidden: int = 256,
        mlp_hidden: Sequence[int] = (256, 256),
        lstm_layers: int = 1,
    ) -> None:
        super().__init__()
        self.trunk = RecurrentTrunk(obs_norm, obs_dim, lstm_hidden, mlp_hidden, lstm_layers)
        self.value = nn.Linear(self.trunk.out_features, 1)

    def step(self, obs, h, c, is_init):  # noqa: ANN001, ANN201
        """One step: ``(value [B, 1], h_next, c_next)``."""
        features, _, h1, c1 = self.trunk.step(obs, h, c, is_init)
        return self.value(features), h1, c1

    def sequence(self, obs, h, c, is_init):  # noqa: ANN001, ANN201
        """Whole sub-trajectories: values ``[B, T, 1]``."""
        return self.value(self.trunk.sequence(obs, h, c, is_init))


def gaussian_log_prob(action: torch.Tensor, loc: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """Log-density of a diagonal Gaussian, summed over the last dim (as ``IndependentNormal``)."""
    var = scale.square()
    log_scale = scale.log()
    return (
        -((action - loc).square()) / (2 * var) - log_scale - 0.5 * math.log(2 * math.pi)
    ).sum(-1)
