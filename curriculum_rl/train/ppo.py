"""The PPO step: GAE on a collected batch, then epochs of minibatch updates over sub-trajectories.

Built from TorchRL's ``GAE`` and ``ClipPPOLoss``. Values come from collection (the critic runs
in the collection policy, so its recurrent state is the true one); the value of each step's next
observation is one batched critic step from the stored post-step state, which bootstraps
time-limit truncations correctly. Minibatches are whole sub-trajectories of
``sequence_length`` steps, each starting from the recurrent state stored at collection.

With ``update_threads=2`` the critic's loss runs forward and backward on a second thread while
the actor's runs on the calling one. Actor and critic are separate networks, so the two
backward passes touch disjoint parameters and give the same gradients as one backward of the
summed loss. A small LSTM minibatch is latency-bound on one core, and the second core is idle
during the update (collection waits for it): 1.3-1.8x per minibatch step, measured in
``bench/update_components.py``.

With ``target_kl`` set the learning rate adapts after each batch to the batch's mean
approximate KL (the rule of rl_games' adaptive schedule): divided by 1.5 when the KL exceeded
twice the target, multiplied by 1.5 when it stayed under half of it, kept within
``[lr_min, lr]``. The rate in use lives in the optimizer's state, so checkpoints carry it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.validate import ADVANTAGE_NORMS
from curriculum_rl.models.policy import LOG_PROB_KEY, SequenceCritic, loss_actor
from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic


class TrainingDivergedError(RuntimeError):
    """A non-finite value appeared in observations, losses or gradients."""


_LOSS_KEYS = (
    "observation",
    "is_init",
    "actor_h",
    "actor_c",
    "critic_h",
    "critic_c",
    "action",
    LOG_PROB_KEY,
    "advantage",
    "value_target",
    "state_value",
)
_LOSS_TERMS = ("loss_objective", "loss_critic", "loss_entropy")
_LOGGED = (
    "loss_objective",
    "loss_critic",
    "loss_entropy",
    "entropy",
    "clip_fraction",
    "kl_approx",
)


def _adam(params: list[torch.nn.Parameter], lr: float, eps: float) -> torch.optim.Adam:
    """Adam with the fused kernel where available: on the CPU it is ~9x faster than the default
    per-tensor loop, which otherwise dominates small-minibatch updates."""
    try:
        return torch.optim.Adam(params, lr=lr, eps=eps, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=lr, eps=eps)


def check_batch_shapes(
    settings: Mapping[str, Any], num_envs: int, rollout_length: int | None = None
) -> None:
    """Refuse batch shapes the update cannot split: ``steps_per_env`` a multiple of the
    collector's ``rollout_length`` (if given), ``sequence_length`` dividing it and the
    ``minibatch_size``, a minibatch no larger than the batch."""
    steps = int(settings["steps_per_env"])
    if rollout_length is not None and steps % rollout_length:
        raise ConfigError(
            f"algo.steps_per_env={steps} must be a multiple of "
            f"collector.rollout_length={rollout_length}"
        )
    seq, mb = int(settings["sequence_length"]), int(settings["minibatch_size"])
    if steps % seq or mb % seq:
        raise ConfigError(
            f"algo.sequence_length={seq} must divide algo.steps_per_env={steps} and "
            f"algo.minibatch_size={mb}"
        )
    if mb > steps * num_envs:
        raise ConfigError(
            f"algo.minibatch_size={mb} exceeds a batch of {steps} x {num_envs} = "
            f"{steps * num_envs} frames"
        )


def explained_variance(predicted: torch.Tensor, target: torch.Tensor) -> float:
    """``1 - Var(target - predicted) / Var(target)`` over all frames (NaN for a constant target):
    how much of the return's variance the collection-time values explain, as SB3 logs it."""
    target, predicted = target.reshape(-1).double(), predicted.reshape(-1).double()
    total = target.var(correction=0)
    if total == 0:
        return float("nan")
    return float(1.0 - (target - predicted).var(correction=0) / total)


def _norm_exclude_dims(settings: Mapping[str, Any]) -> tuple[int, ...]:
    """TorchRL's dims left out of the advantage statistics: none for ``minibatch``; the sequence
    dim of a ``[sequences, steps]`` minibatch for ``sequence`` (each sub-trajectory standardised
    on its own, as a minibatch of one sequence is)."""
    scope = str(settings.get("advantage_norm", "minibatch"))
    if scope not in ADVANTAGE_NORMS:
        raise ConfigError(f"algo.advantage_norm={scope!r}; choices: {', '.join(ADVANTAGE_NORMS)}")
    return (0,) if scope == "sequence" else ()


class PPO:
    """LSTM-PPO updates with settings that stages may change (see ``Stage.algo``).

    Args:
        actor: recurrent actor.
        critic: recurrent critic.
        settings: algorithm settings (``lr``, ``clip_epsilon``, ``entropy_coeff``, ...).
    """

    def __init__(
        self, actor: RecurrentActor, critic: RecurrentCritic, settings: Mapping[str, Any]
    ) -> None:
        self.actor, self.critic = actor, critic
        self.loss = ClipPPOLoss(
            loss_actor(actor),
            SequenceCritic(critic),
            clip_epsilon=float(settings["clip_epsilon"]),
            entropy_coeff=float(settings["entropy_coeff"]),
            critic_coeff=float(settings["critic_coeff"]),
            loss_critic_type="l2",
            normalize_advantage=bool(settings.get("normalize_advantage", True)),
            normalize_advantage_exclude_dims=_norm_exclude_dims(settings),
            functional=False,
            # TorchRL takes the variance over dim 0 only: degenerate for [1, T] minibatches.
            log_explained_variance=False,
        )
        self.loss.set_keys(sample_log_prob=LOG_PROB_KEY)
        # The actor's terms alone and the critic's thread, for the two-thread update (built
        # when first needed).
        self._actor_loss: ClipPPOLoss | None = None
        self._critic_thread: ThreadPoolExecutor | None = None
        self.gae = GAE(
            gamma=float(settings["gamma"]),
            lmbda=float(settings["gae_lambda"]),
            value_network=None,
        )
        self.parameters = [*actor.parameters(), *critic.parameters()]
        self.optimizer = _adam(
            self.parameters, lr=float(settings["lr"]), eps=float(settings.get("adam_eps", 1e-5))
        )
        self.settings: dict[str, Any] = {}
        self._lr_setting: float | None = None  # the configured rate the current one started at
        self.lr = float(settings["lr"])  # the rate in use (adapted when target_kl is set)
        self.apply_settings(settings)

    def apply_settings(self, settings: Mapping[str, Any]) -> None:
        """Use new settings from now on (learning rate, clip, coefficients, batch shapes)."""
        self.settings.update(settings)
        s = self.settings
        # A new configured rate starts there; without target_kl the configured rate is the rate.
        if float(s["lr"]) != self._lr_setting or not s.get("target_kl"):
            self._lr_setting = self.lr = float(s["lr"])
        self._set_lr(self.lr)
        threads = int(s.get("update_threads", 1))
        if threads not in (1, 2):
            raise ConfigError(f"algo.update_threads={threads}; choices: 1, 2")
        if threads == 2 and self._actor_loss is None:
            self._actor_loss = ClipPPOLoss(
                loss_actor(self.actor),
                None,
                entropy_coeff=float(s["entropy_coeff"]),
                normalize_advantage=bool(s.get("normalize_advantage", True)),
                normalize_advantage_exclude_dims=_norm_exclude_dims(s),
                functional=False,
            )
            self._actor_loss.set_keys(sample_log_prob=LOG_PROB_KEY)
        for loss in (self.loss, self._actor_loss):
            if loss is not None:
                loss.normalize_advantage = bool(s.get("normalize_advantage", True))
                loss.normalize_advantage_exclude_dims = _norm_exclude_dims(s)
                loss.clip_epsilon.fill_(float(s["clip_epsilon"]))
                loss.entropy_coeff.fill_(float(s["entropy_coeff"]))
        self.loss.critic_coeff.fill_(float(s["critic_coeff"]))
        self.gae.gamma.fill_(float(s["gamma"]))
        self.gae.lmbda.fill_(float(s["gae_lambda"]))

    def _set_lr(self, lr: float) -> None:
        self.lr = lr
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    def _lr_bounds(self) -> tuple[float, float]:
        """``(lr_min, lr)``: the range ``target_kl`` adapts the rate within."""
        return float(self.settings.get("lr_min", 1e-6)), float(self.settings["lr"])

    def _adapt_lr(self, kl: float) -> None:
        """After a batch: move the rate against the batch's mean approximate KL."""
        target = self.settings.get("target_kl")
        if not target or not math.isfinite(kl):
            return
        low, high = self._lr_bounds()
        if kl > 2.0 * float(target):
            self._set_lr(max(self.lr / 1.5, low))
        elif kl < 0.5 * float(target):
            self._set_lr(min(self.lr * 1.5, high))

    def reset_optimizer(self) -> None:
        """Forget Adam's moment estimates (a transition configured to reset the optimizer)."""
        self.optimizer.state.clear()

    @torch.no_grad()
    def compute_advantages(self, batch: TensorDictBase) -> TensorDictBase:
        """Add ``advantage`` and ``value_target`` to a ``[N, T]`` batch (rewards already scaled)."""
        nxt = batch.get("next")
        flat = nxt.reshape(-1)
        value, _, _ = self.critic.step(
            flat.get("observation"),
            flat.get("critic_h"),
            flat.get("critic_c"),
            torch.zeros(flat.shape[0], 1, dtype=torch.bool, device=flat.device),
        )
        nxt.set("state_value", value.reshape(*batch.shape, 1))
        return self.gae(batch)

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """Run ``epochs`` passes of minibatch updates over ``batch``; return mean statistics."""
        s = self.settings
        seq_len, mb_frames = int(s["sequence_length"]), int(s["minibatch_size"])
        n_env, n_steps = batch.shape
        check_batch_shapes({**s, "steps_per_env": n_steps}, n_env)
        chunks = batch.select(*_LOSS_KEYS).reshape(n_env, n_steps // seq_len, seq_len)
        chunks = chunks.reshape(-1, seq_len)
        per_mb = mb_frames // seq_len
        totals = dict.fromkeys((*_LOGGED, "grad_norm"), 0.0)
        count = 0
        for _ in range(int(s["epochs"])):
            order = torch.randperm(chunks.shape[0], device=chunks.device)
            for start in range(0, chunks.shape[0] - per_mb + 1, per_mb):
                minibatch = chunks[order[start : start + per_mb]]
                out = self._gradients(minibatch)
                grad_norm = torch.nn.utils.clip_grad_norm_(
                    self.parameters, float(s["max_grad_norm"])
                )
                if not torch.isfinite(grad_norm):
                    raise TrainingDivergedError(f"non-finite gradient norm ({grad_norm.item()})")
                self.optimizer.step()
                for key in _LOGGED:
                    if key in out.keys():
                        totals[key] += float(out[key].detach().float().mean())
                totals["grad_norm"] += float(grad_norm)
                count += 1
        stats = {f"train/{k}": v / max(count, 1) for k, v in totals.items()}
        stats["train/explained_variance"] = explained_variance(
            batch.get("state_value"), batch.get("value_target")
        )
        stats["train/updates"] = float(count)
        stats["train/action_std"] = float(self.actor.head.log_std.detach().exp().mean())
        stats["train/lr"] = self.lr  # the rate this batch was trained at
        self._adapt_lr(stats["train/kl_approx"])
        return stats

    def _gradients(self, minibatch: TensorDictBase) -> TensorDictBase:
        """The loss terms of one minibatch, their gradients left in the parameters' ``.grad``."""
        self.optimizer.zero_grad(set_to_none=True)
        if int(self.settings.get("update_threads", 1)) == 1 or self._actor_loss is None:
            out = self.loss(minibatch)
            total = self._checked_total(out)
            total.backward()
            return out
        if self._critic_thread is None:
            self._critic_thread = ThreadPoolExecutor(1, thread_name_prefix="ppo-critic")
        # The critic's job gets its own shallow copy: the critic network writes its values
        # into the tensordict it is given.
        critic_job = self._critic_thread.submit(self._critic_gradients, minibatch.clone(False))
        try:
            out = self._actor_loss(minibatch)
            actor_total = out["loss_objective"] + out["loss_entropy"]
            if torch.isfinite(actor_total):
                actor_total.backward()
        finally:
            loss_critic = critic_job.result()
        out.set("loss_critic", loss_critic)
        self._checked_total(out)
        return out

    def _critic_gradients(self, minibatch: TensorDictBase) -> torch.Tensor:
        # loss_critic is ClipPPOLoss's own critic term (critic_coeff included); its forward
        # reduces it by the mean, as here.
        loss_critic = self.loss.loss_critic(minibatch)[0].mean()
        if torch.isfinite(loss_critic):
            loss_critic.backward()
        return loss_critic.detach()

    @staticmethod
    def _checked_total(out: TensorDictBase) -> torch.Tensor:
        total = sum(out[k] for k in _LOSS_TERMS)
        if not torch.isfinite(total):
            terms = ", ".join(f"{k}={out[k].item():.4g}" for k in _LOSS_TERMS)
            raise TrainingDivergedError(f"non-finite PPO loss ({terms})")
        return total

    def close(self) -> None:
        """Stop the critic's thread, if one was started (a later update starts it again)."""
        if self._critic_thread is not None:
            self._critic_thread.shutdown()
            self._critic_thread = None

    def state_dict(self) -> dict[str, Any]:
        """Optimizer state (settings are re-derived from the curriculum on resume)."""
        return self.optimizer.state_dict()

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore the optimizer state, keeping the current settings' learning rate (with
        ``target_kl``: the saved, adapted rate, within the current bounds)."""
        self.optimizer.load_state_dict(state)
        groups = state.get("param_groups") or [{}]
        if self.settings.get("target_kl") and "lr" in groups[0]:
            low, high = self._lr_bounds()
            self.lr = min(max(float(groups[0]["lr"]), low), high)
        self.apply_settings(self.settings)
