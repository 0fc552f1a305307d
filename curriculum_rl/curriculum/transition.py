"""What happens at a stage boundary, independent of any simulator or trainer."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from curriculum_rl.curriculum.curriculum import Curriculum

# Which weights a stage starts from: the previous stage's best evaluated snapshot (the
# reference loaded each step's EvalCallback best model and the VecNormalize saved with it), or
# the weights at the moment of promotion.
HANDOFFS = ("best", "current")


@dataclass(frozen=True)
class TransitionPlan:
    """What entering a stage takes, as data the training loop carries out, in this order: hand
    the weights over (``handoff``), send ``params`` to every env (from each next episode start),
    use ``algo`` from now on, reset the optimizer / normaliser if asked (after the hand-off, so
    a reset applies to the weights handed over), log ``stage_start``, write a checkpoint.

    Attributes:
        stage: the new stage's index (also the params' version the envs report back).
        name: its name.
        params: its env params.
        algo: the algorithm settings in effect from now on (the run's base plus every
            override up to this stage).
        handoff: which weights the stage starts from (one of :data:`HANDOFFS`), or ``None`` at
            a run's start or resume (nothing to hand over).
        reset_optimizer: forget Adam's moment estimates.
        reset_normalizer: forget observation/reward normalisation statistics.
        checkpoint: write a (kept) checkpoint once the stage is set up.
        event: the ``stage_start`` event's fields (the hand-off's are added when it is done).
    """

    stage: int
    name: str
    params: Any
    algo: dict[str, Any]
    handoff: str | None
    reset_optimizer: bool
    reset_normalizer: bool
    checkpoint: bool
    event: dict[str, Any]

    @property
    def checkpoint_reason(self) -> str:
        return f"stage {self.stage} ({self.name}) start"


@dataclass(frozen=True)
class StageTransition:
    """Options of a stage boundary; a stage's ``transition`` dict overrides them for that stage.

    Attributes:
        reset_optimizer: forget Adam's moment estimates (the reference kept them).
        reset_normalizer: forget observation/reward statistics (the reference kept them across
            all 32 steps).
        checkpoint: write a checkpoint right after the transition.
        handoff: ``best`` starts the new stage from the previous stage's best evaluated
            snapshot (weights, normaliser, optimizer and reward-scaler state), as the reference
            did; ``current`` from the weights at promotion.
    """

    reset_optimizer: bool = False
    reset_normalizer: bool = False
    checkpoint: bool = True
    handoff: str = "best"

    def __post_init__(self) -> None:
        if self.handoff not in HANDOFFS:
            raise ValueError(f"handoff={self.handoff!r}; choices: {', '.join(HANDOFFS)}")

    def plan(
        self,
        curriculum: Curriculum,
        base_algo: Mapping[str, Any],
        global_frames: int,
        reason: str,
        boundary: bool = True,
    ) -> TransitionPlan:
        """What bringing the run to the curriculum's current stage takes.

        Asked after :meth:`Curriculum.observe` moved the cursor (``boundary``: the weights are
        handed over first), and once at the start of a run or on resume (``boundary=False``)
        to set the first stage up. The stage's own ``transition`` dict overrides these options.
        """
        stage = curriculum.stage
        options = replace(self, **stage.transition)
        return TransitionPlan(
            stage=curriculum.index,
            name=stage.name,
            params=stage.params,
            algo=curriculum.algo_settings(base_algo),
            handoff=options.handoff if boundary else None,
            # a run's start or resume has nothing new to forget, and has just been saved
            reset_optimizer=options.reset_optimizer and boundary,
            reset_normalizer=options.reset_normalizer and boundary,
            checkpoint=options.checkpoint and boundary,
            event={
                "stage": curriculum.index,
                "name": stage.name,
                "frames": global_frames,
                "reason": reason,
                "algo": dict(stage.algo),
                "reset_optimizer": options.reset_optimizer and boundary,
                "reset_normalizer": options.reset_normalizer and boundary,
            },
        )
