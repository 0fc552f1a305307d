"""What happens at a stage boundary, independent of any simulator or trainer."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Protocol

from curriculum_rl.curriculum.curriculum import Curriculum

# Which weights a stage starts from: the previous stage's best evaluated snapshot (the
# reference loaded each step's EvalCallback best model and the VecNormalize saved with it), or
# the weights at the moment of promotion.
HANDOFFS = ("best", "current")


class TransitionTarget(Protocol):
    """The trainer side of a transition (a fake one is enough in tests)."""

    def hand_off(self, mode: str) -> Mapping[str, Any]:
        """Load the weights the new stage starts from (``mode`` is one of :data:`HANDOFFS`).

        Returns the fields that describe what was used: ``handoff`` (``best`` or ``current``),
        ``handoff_frame``, ``handoff_value`` and, when ``best`` was asked for but no snapshot
        exists, ``handoff_note``.
        """

    def set_env_params(self, params: Any, version: int) -> None:
        """Send the new stage's params to every env (effective at each next episode start)."""

    def apply_algo_settings(self, settings: Mapping[str, Any]) -> None:
        """Use these algorithm settings from now on."""

    def reset_optimizer(self) -> None:
        """Forget the optimizer's state."""

    def reset_normalizer(self) -> None:
        """Forget observation and reward normalisation statistics."""

    def log_event(self, kind: str, **fields: Any) -> None:
        """Record an event in the run directory."""

    def save_checkpoint(self, reason: str) -> None:
        """Write a checkpoint (kept, for transitions)."""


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

    def apply(
        self,
        curriculum: Curriculum,
        target: TransitionTarget,
        base_algo: Mapping[str, Any],
        global_frames: int,
        reason: str,
        boundary: bool = True,
    ) -> dict[str, Any]:
        """Bring ``target`` to the curriculum's current stage; returns the logged event fields.

        Called after :meth:`Curriculum.observe` moved the cursor (``boundary``: hand the weights
        over first), and once at the start of a run or on resume (``boundary=False``) to set the
        first stage up.
        """
        stage = curriculum.stage
        options = replace(self, **stage.transition)
        handoff: dict[str, Any] = {}
        if boundary:
            handoff = dict(target.hand_off(options.handoff))
            curriculum.record_handoff(
                handoff["handoff"], handoff.get("handoff_frame"), handoff.get("handoff_value")
            )
        settings = curriculum.algo_settings(base_algo)
        target.set_env_params(stage.params, curriculum.index)
        target.apply_algo_settings(settings)
        if options.reset_optimizer:
            target.reset_optimizer()
        if options.reset_normalizer:
            target.reset_normalizer()
        fields = {
            "stage": curriculum.index,
            "name": stage.name,
            "frames": global_frames,
            "reason": reason,
            "algo": dict(stage.algo),
            "reset_optimizer": options.reset_optimizer,
            "reset_normalizer": options.reset_normalizer,
            **handoff,
        }
        target.log_event("stage_start", **fields)
        if options.checkpoint:
            target.save_checkpoint(f"stage {curriculum.index} ({stage.name}) start")
        return fields
