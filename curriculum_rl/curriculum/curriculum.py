"""The curriculum: ordered stages, a cursor, and the timeline of what happened."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from enum import Enum
from typing import Any, Literal

from curriculum_rl.curriculum.criteria import Decision
from curriculum_rl.curriculum.stage import Stage

AfterLast = Literal["continue", "stop"]


@dataclass
class StageRecord:
    """One line of the curriculum timeline.

    Attributes:
        index: stage index.
        name: stage name.
        start_frame: global frame count when the stage started.
        end_frame: global frame count when it ended (``None`` while running).
        reason: why it ended (the criterion's reason), if it did.
        metric: the metric that promoted, if any.
        value: its value at promotion.
        handoff: which weights the stage started from: ``best`` (the previous stage's best
            evaluated snapshot) or ``current`` (the weights at promotion); ``None`` for a run's
            first stage.
        handoff_frame: global frame count of those weights (the best evaluation's, or the
            promotion's).
        handoff_value: the previous stage's promotion metric at that frame, if evaluated.
    """

    index: int
    name: str
    start_frame: int
    end_frame: int | None = None
    reason: str | None = None
    metric: str | None = None
    value: float | None = None
    handoff: str | None = None
    handoff_frame: int | None = None
    handoff_value: float | None = None


class Outcome(Enum):
    """What an evaluation meant for the curriculum."""

    STAYED = "stayed"  # the stage goes on
    PROMOTED = "promoted"  # the stage was mastered and the next one begins
    MASTERED = "mastered"  # the last stage was mastered; training goes on ("continue")
    FINISHED = "finished"  # the last stage was mastered and the run ends ("stop")


@dataclass(frozen=True)
class CurriculumDecision:
    """What :meth:`Curriculum.observe` decided.

    Attributes:
        outcome: what it means for the run.
        from_stage: index before the decision.
        to_stage: index after the decision.
        decision: the criterion's decision.
    """

    outcome: Outcome
    from_stage: int
    to_stage: int
    decision: Decision


class Curriculum:
    """Ordered stages plus a cursor, advanced by promotion criteria.

    Args:
        stages: the stages, in order (at least one; names unique).
        after_last: when the last stage's criterion fires, ``"stop"`` ends the run;
            ``"continue"`` keeps training on the last stage until the run's frame budget.

    Frames are counted per stage by the caller (``frames_in_stage``), so frames collected under
    an earlier stage's params never count toward a later stage's criterion.
    """

    def __init__(self, stages: Sequence[Stage], after_last: AfterLast = "continue") -> None:
        if not stages:
            raise ValueError("a curriculum needs at least one stage")
        names = [s.name for s in stages]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"stage names must be unique; repeated: {duplicates}")
        if after_last not in ("continue", "stop"):
            raise ValueError(f"after_last must be 'continue' or 'stop', got {after_last!r}")
        self.stages = list(stages)
        self.after_last: AfterLast = after_last
        self.index = 0
        self.mastered_last = False
        self.timeline: list[StageRecord] = [StageRecord(0, self.stages[0].name, 0)]

    @property
    def stage(self) -> Stage:
        """The current stage."""
        return self.stages[self.index]

    @property
    def is_last(self) -> bool:
        """Whether the cursor is on the last stage."""
        return self.index == len(self.stages) - 1

    def stage_index(self, ref: str | int) -> int:
        """The index of a stage given by name or index (``3`` or ``"3"``)."""
        names = [s.name for s in self.stages]
        if isinstance(ref, str) and ref in names:
            return names.index(ref)
        text = str(ref).strip()
        if text.isdigit() and int(text) < len(names):
            return int(text)
        raise ValueError(
            f"no stage {ref!r}; give a stage name or an index 0-{len(names) - 1}; stages: "
            f"{', '.join(names)}"
        )

    def start_at(self, index: int, global_frames: int = 0) -> None:
        """Put the cursor on stage ``index`` with a fresh timeline (a run that starts mid-way)."""
        if not 0 <= index < len(self.stages):
            raise ValueError(f"stage index {index} out of range 0-{len(self.stages) - 1}")
        self.index, self.mastered_last = index, False
        self.stage.criterion.reset()
        self.timeline = [StageRecord(index, self.stage.name, global_frames)]

    def record_handoff(self, handoff: str, frame: int | None, value: float | None) -> None:
        """Note in the current stage's timeline record which weights it started from."""
        record = self.timeline[-1]
        record.handoff, record.handoff_frame, record.handoff_value = handoff, frame, value

    @property
    def stage_start_frame(self) -> int:
        """Global frame count at which the current stage started."""
        return self.timeline[-1].start_frame

    def observe(
        self, metrics: Mapping[str, float], frames_in_stage: int, global_frames: int
    ) -> CurriculumDecision:
        """Feed one evaluation's metrics to the current stage's criterion and move on if mastered.

        Args:
            metrics: metric name -> value (``eval/*``, ``train/*``).
            frames_in_stage: frames collected under the current stage's params.
            global_frames: the run's frame counter (recorded in the timeline).
        """
        before = self.index
        if self.mastered_last:  # training on past mastery of the last stage ("continue")
            return CurriculumDecision(Outcome.STAYED, before, before, Decision(False))
        decision = self.stage.criterion.update(metrics, frames_in_stage)
        if not decision.promote:
            return CurriculumDecision(Outcome.STAYED, before, before, decision)
        record = self.timeline[-1]
        record.end_frame, record.reason = global_frames, decision.reason
        record.metric, record.value = decision.metric, decision.value
        if self.is_last:
            self.mastered_last = True
            outcome = Outcome.FINISHED if self.after_last == "stop" else Outcome.MASTERED
            return CurriculumDecision(outcome, before, before, decision)
        self.index += 1
        self.stage.criterion.reset()
        self.timeline.append(StageRecord(self.index, self.stage.name, global_frames))
        return CurriculumDecision(Outcome.PROMOTED, before, self.index, decision)

    def algo_settings(self, base: Mapping[str, Any]) -> dict[str, Any]:
        """The algorithm settings in effect now: ``base`` plus every override up to this stage."""
        settings = dict(base)
        for stage in self.stages[: self.index + 1]:
            settings.update(stage.algo)
        return settings

    def state_dict(self) -> dict[str, Any]:
        """Cursor, per-stage criterion state and timeline, as plain data."""
        return {
            "index": self.index,
            "mastered_last": self.mastered_last,
            "stage_names": [s.name for s in self.stages],
            "criterion": self.stage.criterion.state_dict(),
            "timeline": [asdict(r) for r in self.timeline],
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict`; the stage list must be the one the state was saved with.

        Timelines saved before a :class:`StageRecord` field existed load with its default.
        """
        names = [s.name for s in self.stages]
        if list(state["stage_names"]) != names:
            raise ValueError(
                "the checkpoint's curriculum has different stages than the configured one:\n"
                f"  checkpoint: {list(state['stage_names'])}\n  configured: {names}"
            )
        self.index = int(state["index"])
        self.mastered_last = bool(state["mastered_last"])
        self.stage.criterion.reset()
        self.stage.criterion.load_state_dict(state["criterion"])
        known = set(StageRecord.__dataclass_fields__)
        self.timeline = [
            StageRecord(**{k: v for k, v in r.items() if k in known}) for r in state["timeline"]
        ]
