"""Running statistics for observation normalisation and reward scaling (VecNormalize semantics)."""

from __future__ import annotations

import torch
from torch import nn


class RunningMeanStd(nn.Module):
    """Running mean and variance over a feature vector, merged batch-wise (Chan et al.).

    Buffers (saved in ``state_dict``): ``mean``, ``var``, ``count``. ``normalize`` maps
    ``x -> clip((x - mean) / sqrt(var + eps), ±clip)``. The statistics change only through
    :meth:`update`, which the trainer calls between PPO updates, so collection and the loss of one
    batch see the same normalisation.

    Args:
        shape: feature shape.
        clip: absolute bound of normalised values (10, as SB3's VecNormalize).
        eps: added to the variance.
    """

    def __init__(self, shape: int | tuple[int, ...], clip: float = 10.0, eps: float = 1e-8):
        super().__init__()
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        self.register_buffer("mean", torch.zeros(shape, dtype=torch.float64))
        self.register_buffer("var", torch.ones(shape, dtype=torch.float64))
        # Starts at eps as VecNormalize does, so the first update is (almost) a plain assignment.
        self.register_buffer("count", torch.tensor(1e-4, dtype=torch.float64))
        # float32 shift and scale used on the hot path. They are buffers, not cached attributes,
        # so weight syncs to collector workers and state_dict loads carry them too.
        self.register_buffer("shift", torch.zeros(shape, dtype=torch.float32))
        self.register_buffer("scale", torch.ones(shape, dtype=torch.float32))
        self.clip, self.eps = float(clip), float(eps)
        self._refresh()

    def _refresh(self) -> None:
        self.shift.copy_(self.mean)
        self.scale.copy_((self.var + self.eps).rsqrt())

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge the statistics of ``x`` (any leading batch dims) into the running ones."""
        x = x.reshape(-1, *self.mean.shape).to(torch.float64)
        if x.shape[0] == 0:
            return
        batch_mean, batch_var, n = x.mean(0), x.var(0, unbiased=False), x.shape[0]
        delta = batch_mean - self.mean
        total = self.count + n
        new_mean = self.mean + delta * n / total
        m2 = self.var * self.count + batch_var * n + delta.square() * self.count * n / total
        self.mean.copy_(new_mean)
        self.var.copy_(m2 / total)
        self.count.copy_(total)
        self._refresh()

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        """Normalise ``x`` with the current statistics."""
        return ((x - self.shift) * self.scale).clamp(-self.clip, self.clip)

    def reset_statistics(self) -> None:
        """Forget everything (a stage transition configured to reset the normaliser)."""
        self.mean.zero_()
        self.var.fill_(1.0)
        self.count.fill_(1e-4)
        self._refresh()


class RewardScaler(nn.Module):
    """Scale rewards by the running std of the discounted return (VecNormalize ``norm_reward``).

    For each env the discounted return ``R <- gamma * R + r`` is tracked across steps (reset at
    episode ends); its running variance scales the rewards: ``r / sqrt(var + eps)``, clipped.

    Args:
        num_envs: number of parallel envs in a batch row.
        gamma: discount used for the return (the PPO gamma, as VecNormalize's default).
        clip: absolute bound of scaled rewards.
    """

    def __init__(self, num_envs: int, gamma: float = 0.99, clip: float = 10.0, eps: float = 1e-8):
        super().__init__()
        self.stats = RunningMeanStd(())
        self.register_buffer("returns", torch.zeros(num_envs, dtype=torch.float64))
        self.gamma, self.clip, self.eps = float(gamma), float(clip), float(eps)

    @torch.no_grad()
    def scale_batch(self, reward: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
        """Scale a collected ``[N, T]`` reward batch in time order; returns the scaled rewards.

        ``done[n, t]`` marks the last step of an episode (its return restarts after it).
        """
        reward64 = reward.to(torch.float64)
        scaled = torch.empty_like(reward)
        for t in range(reward.shape[1]):
            self.returns.mul_(self.gamma).add_(reward64[:, t])
            self.stats.update(self.returns)
            std = (self.stats.var + self.eps).sqrt()
            scaled[:, t] = (reward64[:, t] / std).clamp(-self.clip, self.clip).to(reward.dtype)
            self.returns.masked_fill_(done[:, t], 0.0)
        return scaled

    def reset_statistics(self) -> None:
        """Forget the return statistics and the running returns."""
        self.stats.reset_statistics()
        self.returns.zero_()
