"""TensorDict faces of the actor and critic: one fused module for collection, two for the loss.

Collection runs actor and critic together in one module (one pass over the TensorDict per step,
no transforms): it samples the action, stores its log-probability and the state value, and writes
both networks' next recurrent states under ``("next", ...)``. The loss modules run the networks
in sequence mode over ``[B, T]`` minibatches.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import (
    ProbabilisticTensorDictModule,
    ProbabilisticTensorDictSequential,
    TensorDictModuleBase,
)
from torchrl.modules import IndependentNormal

from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic, gaussian_log_prob

ACTOR_STATE = ("actor_h", "actor_c")
CRITIC_STATE = ("critic_h", "critic_c")
LOG_PROB_KEY = "action_log_prob"


class CollectorPolicy(TensorDictModuleBase):
    """Actor + critic in step mode, for the collector (stochastic) or evaluation (mean action).

    Args:
        actor: the recurrent actor.
        critic: the recurrent critic.
        deterministic: take the mean action instead of sampling.
    """

    def __init__(
        self, actor: RecurrentActor, critic: RecurrentCritic, deterministic: bool = False
    ) -> None:
        super().__init__()
        self.actor, self.critic, self.deterministic = actor, critic, deterministic
        self.in_keys = ["observation", "is_init", *ACTOR_STATE, *CRITIC_STATE]
        self.out_keys = [
            "loc",
            "scale",
            "action",
            LOG_PROB_KEY,
            "state_value",
            *(("next", k) for k in (*ACTOR_STATE, *CRITIC_STATE)),
        ]

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict.get("observation")
        is_init = tensordict.get("is_init")
        loc, scale, ah, ac = self.actor.step(
            obs, tensordict.get("actor_h"), tensordict.get("actor_c"), is_init
        )
        value, ch, cc = self.critic.step(
            obs, tensordict.get("critic_h"), tensordict.get("critic_c"), is_init
        )
        action = loc if self.deterministic else loc + scale * torch.randn_like(loc)
        tensordict.update(
            {
                "loc": loc,
                "scale": scale,
                "action": action,
                LOG_PROB_KEY: gaussian_log_prob(action, loc, scale),
                "state_value": value,
                ("next", "actor_h"): ah,
                ("next", "actor_c"): ac,
                ("next", "critic_h"): ch,
                ("next", "critic_c"): cc,
            }
        )
        return tensordict


class SequenceActor(TensorDictModuleBase):
    """The actor over ``[B, T]`` sub-trajectories: writes ``loc`` and ``scale``."""

    def __init__(self, actor: RecurrentActor) -> None:
        super().__init__()
        self.actor = actor
        self.in_keys = ["observation", "is_init", *ACTOR_STATE]
        self.out_keys = ["loc", "scale"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        _require_sequence(tensordict)
        loc, scale = self.actor.sequence(
            tensordict.get("observation"),
            tensordict.get("actor_h"),
            tensordict.get("actor_c"),
            tensordict.get("is_init"),
        )
        tensordict.set("loc", loc)
        tensordict.set("scale", scale)
        return tensordict


class SequenceCritic(TensorDictModuleBase):
    """The critic over ``[B, T]`` sub-trajectories: writes ``state_value``."""

    def __init__(self, critic: RecurrentCritic) -> None:
        super().__init__()
        self.critic = critic
        self.in_keys = ["observation", "is_init", *CRITIC_STATE]
        self.out_keys = ["state_value"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        _require_sequence(tensordict)
        value = self.critic.sequence(
            tensordict.get("observation"),
            tensordict.get("critic_h"),
            tensordict.get("critic_c"),
            tensordict.get("is_init"),
        )
        tensordict.set("state_value", value)
        return tensordict


def _require_sequence(tensordict: TensorDictBase) -> None:
    if tensordict.batch_dims != 2:
        raise ValueError(
            "sequence modules take [B, T] sub-trajectories, got a tensordict of batch size "
            f"{tuple(tensordict.batch_size)}"
        )


def loss_actor(actor: RecurrentActor) -> ProbabilisticTensorDictSequential:
    """The probabilistic actor ``ClipPPOLoss`` needs (an ``IndependentNormal`` over actions)."""
    return ProbabilisticTensorDictSequential(
        SequenceActor(actor),
        ProbabilisticTensorDictModule(
            in_keys=["loc", "scale"],
            out_keys=["action"],
            distribution_class=IndependentNormal,
            return_log_prob=True,
            log_prob_key=LOG_PROB_KEY,
        ),
    )
