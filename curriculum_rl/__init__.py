"""curriculum-rl: curriculum reinforcement learning for musculoskeletal motor control.

The public API of the generic core (importing it loads no simulator and no torch):

* curricula: :class:`Stage`, :class:`Curriculum` (its :class:`Outcome`), :class:`StageTransition`
  (its :class:`TransitionPlan`), promotion criteria (:class:`MetricThreshold`, :class:`Plateau`,
  :class:`FrameBudget`, :class:`AnyOf`, :class:`AllOf`, :class:`Never`), stage generators
  (:func:`stages_from_entries`, :func:`sds_shape`, :func:`single_stage`,
  :class:`PromotionDefaults`);
* tasks: :class:`TaskPlugin`, :class:`MetricSpec`, :func:`list_tasks`, :func:`load_task`;
* environments: the :class:`BatchedEnv` protocol and :class:`StepResult`.
"""

from curriculum_rl.curriculum.criteria import (
    AllOf,
    AnyOf,
    Decision,
    FrameBudget,
    MetricThreshold,
    Never,
    Plateau,
    PromotionCriterion,
    criterion_from_config,
)
from curriculum_rl.curriculum.curriculum import (
    Curriculum,
    CurriculumDecision,
    Outcome,
    StageRecord,
)
from curriculum_rl.curriculum.generators import (
    PromotionDefaults,
    SDSKnobs,
    sds_shape,
    single_stage,
    stages_from_entries,
)
from curriculum_rl.curriculum.stage import Stage, replace_params
from curriculum_rl.curriculum.table import format_stage_table
from curriculum_rl.curriculum.transition import StageTransition, TransitionPlan
from curriculum_rl.envs.batched import BatchedEnv, StepResult
from curriculum_rl.registry import MetricSpec, TaskPlugin, list_tasks, load_task

__version__ = "0.1.0"

__all__ = [
    "AllOf",
    "AnyOf",
    "BatchedEnv",
    "Curriculum",
    "CurriculumDecision",
    "Decision",
    "FrameBudget",
    "MetricSpec",
    "MetricThreshold",
    "Never",
    "Outcome",
    "Plateau",
    "PromotionCriterion",
    "PromotionDefaults",
    "SDSKnobs",
    "Stage",
    "StageRecord",
    "StageTransition",
    "StepResult",
    "TaskPlugin",
    "TransitionPlan",
    "criterion_from_config",
    "format_stage_table",
    "list_tasks",
    "load_task",
    "replace_params",
    "sds_shape",
    "single_stage",
    "stages_from_entries",
]
