"""LSTM actor and LSTM critic (separate networks), in step and sequence mode.

Architecture (the reference's, SB3-contrib ``RecurrentPPO`` with ``enable_critic_lstm``):
observation → running normalisation → LSTM(H) → MLP (ReLU) → Gaussian mean with a
state-independent log-std (actor) or a scalar value (critic).

Two ways to run the same weights:

* **step mode** ``step(obs [B, D], h, c, is_init [B])`` — one control step for B envs; the state
  is zeroed where ``is_init`` before it is used. Collection and evaluation use it.
* **sequence mode** ``sequence(obs [B, T, D], h0, c0 [B, T, ...], is_init [B, T])`` — whole
  sub-trajectories in one ``nn.LSTM`` call when no episode starts inside them. Otherwise each
  row is cut at its episode starts into segments, segments of similar length are packed side
  by side (padded at the end, which an LSTM never sees backwards) into a few buckets, each run
  in one call, and the outputs are scattered back. A segment starts from the state stored at
  collection time at its first step (zeros at an episode start). The result equals step mode
  exactly, which a test checks on log-probabilities.

Recurrent states are stored per env as ``[num_layers, H]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from torch import nn

from curriculum_rl.models.lstm_core import check_core, run_lstm
from curriculum_rl.models.normalization import RunningMeanStd


def mlp(
    in_features: int, hidden: Sequence[int], activation: type[nn.Module] = nn.ReLU
) -> nn.Module:
    """Linear layers with an activation after each (empty ``hidden`` -> identity)."""
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_features, width), activation()]
        in_features = width
    return nn.Sequential(*layers)


def segment_layout(is_init: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Where each step of ``[B, T]`` rows goes when rows are cut at episode starts.

    Returns ``(segment, position, starts)``: for every flattened step its segment index and its
    position inside the segment, and the flat indices of the segments' first steps.
    """
    b, t = is_init.shape
    start = is_init.clone()
    start[:, 0] = True
    flat_start = start.reshape(-1)
    segment = flat_start.cumsum(0) - 1
    starts = flat_start.nonzero().squeeze(-1)
    position = torch.arange(b * t, device=is_init.device) - starts[segment]
    return segment, position, starts


# The cost of one more nn.LSTM call (forward + backward), in padded sample-steps: tuned on the
# CPU with LSTM 256 on [8, 128] minibatches with episodes ending inside (0: one call per
# length, 48: 200 ms, 150: 166 ms, 400: 212 ms, one bucket: 585 ms per minibatch).
_CALL_COST = 150
_MAX_BUCKETS = 8


def length_buckets(lengths: torch.Tensor) -> list[torch.Tensor]:
    """Group segments into buckets of similar length, each run as one padded LSTM call.

    Padding every segment to the longest wastes work when episodes end inside the rows (the
    LSTM's cost is proportional to padded sample-steps); each extra call has a fixed cost. Greedy
    splits of the length-sorted segments trade the two (cost in sample-steps: padded steps plus
    ``_CALL_COST`` per call). Returns segment indices per bucket, longest first.
    """
    order = torch.argsort(lengths, descending=True, stable=True)
    ls = lengths[order].tolist()
    bounds = [0, len(ls)]
    for _ in range(_MAX_BUCKETS - 1):
        best_saving, best_cut = 0, None
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            top = ls[a]
            for m in range(a + 1, b):  # cutting at m pads [m, b) to ls[m] instead of top
                saving = (b - m) * (top - ls[m]) - _CALL_COST
                if saving > best_saving:
                    best_saving, best_cut = saving, m
        if best_cut is None:
            break
        bounds = sorted([*bounds, best_cut])
    return [order[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


class RecurrentTrunk(nn.Module):
    """Normalise → LSTM → MLP; the shared body of the actor and the critic networks.

    ``core`` is the LSTM implementation of sequence mode (``auto``, ``fused`` or ``native``:
    :mod:`curriculum_rl.models.lstm_core`); step mode always runs ``torch.lstm_cell``.
    """

    core: str = "native"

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
        out, h1, c1 = self.lstm_step(obs, h, c, is_init)
        return self.mlp(out), out, h1, c1

    def lstm_step(
        self, obs: torch.Tensor, h: torch.Tensor, c: torch.Tensor, is_init: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Normalisation and LSTM for one step: ``(lstm_out, h_next, c_next)``.

        Runs ``torch.lstm_cell`` layer by layer (the same arithmetic as ``nn.LSTM``; one time
        step through ``nn.LSTM`` costs about twice as much on the CPU at collection sizes).
        """
        keep = (~is_init.reshape(-1, 1, 1)).to(h.dtype)
        h, c = h * keep, c * keep
        out = self.obs_norm.normalize(obs)
        hs, cs = [], []
        for k in range(self.lstm.num_layers):
            out, c_k = torch.lstm_cell(
                out,
                (h[:, k], c[:, k]),
                getattr(self.lstm, f"weight_ih_l{k}"),
                getattr(self.lstm, f"weight_hh_l{k}"),
                getattr(self.lstm, f"bias_ih_l{k}"),
                getattr(self.lstm, f"bias_hh_l{k}"),
            )
            hs.append(out)
            cs.append(c_k)
        return out, torch.stack(hs, 1), torch.stack(cs, 1)

    def sequence(
        self, obs: torch.Tensor, h: torch.Tensor, c: torch.Tensor, is_init: torch.Tensor
    ) -> torch.Tensor:
        """Features for ``[B, T]`` steps; ``h``/``c`` are the states stored at every step."""
        b, t = obs.shape[:2]
        is_init = is_init.reshape(b, t)
        x = self.obs_norm.normalize(obs).reshape(b * t, -1)
        if not is_init[:, 1:].any():  # no episode starts inside the rows: one plain call
            keep = (~is_init[:, 0]).to(h.dtype).view(-1, 1, 1)
            h0 = (h[:, 0] * keep).transpose(0, 1).contiguous()
            c0 = (c[:, 0] * keep).transpose(0, 1).contiguous()
            out = run_lstm(self.lstm, x.reshape(b, t, -1), (h0, c0), self.core)
            return self.mlp(out)
        segment, position, starts = segment_layout(is_init)
        lengths = torch.diff(starts, append=torch.tensor([b * t], device=starts.device))
        keep = (~is_init.reshape(-1)[starts]).to(h.dtype).view(-1, 1, 1)
        h_start = h.reshape(b * t, *h.shape[2:])[starts] * keep
        c_start = c.reshape(b * t, *c.shape[2:])[starts] * keep
        bucket_of = torch.empty_like(starts)
        slot_of = torch.empty_like(starts)
        buckets = length_buckets(lengths)
        for i, members in enumerate(buckets):
            bucket_of[members] = i
            slot_of[members] = torch.arange(members.shape[0], device=starts.device)
        step_bucket, step_slot = bucket_of[segment], slot_of[segment]
        out = x.new_empty(b * t, self.lstm.hidden_size)
        for i, members in enumerate(buckets):
            steps = (step_bucket == i).nonzero().squeeze(-1)
            padded = x.new_zeros(members.shape[0], int(lengths[members[0]]), x.shape[-1])
            padded[step_slot[steps], position[steps]] = x[steps]
            state = (
                h_start[members].transpose(0, 1).contiguous(),
                c_start[members].transpose(0, 1).contiguous(),
            )
            y = run_lstm(self.lstm, padded, state, self.core)
            out[steps] = y[step_slot[steps], position[steps]]
        return self.mlp(out.reshape(b, t, -1))


class GaussianHead(nn.Module):
    """Mean from features and a state-independent log-std (one per action)."""

    def __init__(
        self, in_features: int, action_dim: int, log_std_init: float, mean_init: float = 0.0
    ) -> None:
        super().__init__()
        self.mean = nn.Linear(in_features, action_dim)
        if mean_init:
            nn.init.constant_(self.mean.bias, float(mean_init))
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
        mean_init: float = 0.0,
    ) -> None:
        super().__init__()
        self.trunk = RecurrentTrunk(obs_norm, obs_dim, lstm_hidden, mlp_hidden, lstm_layers)
        self.head = GaussianHead(self.trunk.out_features, action_dim, log_std_init, mean_init)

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
    return (-((action - loc).square()) / (2 * var) - log_scale - 0.5 * math.log(2 * math.pi)).sum(
        -1
    )


def build_networks(cfg: Any, obs_dim: int, act_dim: int) -> tuple[RecurrentActor, RecurrentCritic]:
    """Actor and critic of a run config (``cfg.algo``'s sizes), sharing one observation
    normaliser (as VecNormalize in front of both)."""
    a = cfg.algo
    norm = RunningMeanStd(obs_dim, clip=float(a.obs_clip))
    mlp_sizes = tuple(int(w) for w in a.mlp_hidden)
    actor = RecurrentActor(
        norm,
        obs_dim,
        act_dim,
        int(a.lstm_hidden),
        mlp_sizes,
        float(a.log_std_init),
        int(a.lstm_layers),
        float(a.get("action_mean_init", 0.0)) if hasattr(a, "get") else 0.0,
    )
    critic = RecurrentCritic(norm, obs_dim, int(a.lstm_hidden), mlp_sizes, int(a.lstm_layers))
    core = str(a.get("recurrent_core", "native")) if hasattr(a, "get") else "native"
    check_core(core)
    actor.trunk.core = critic.trunk.core = core
    return actor, critic


def recurrent_state_spec(actor: RecurrentActor, critic: RecurrentCritic) -> dict[str, tuple]:
    """The recurrent-state entries the envs must zero at episode starts."""
    a, c = actor.trunk.state_shape, critic.trunk.state_shape
    return {"actor_h": a, "actor_c": a, "critic_h": c, "critic_c": c}
