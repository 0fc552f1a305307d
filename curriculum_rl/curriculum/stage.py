"""A curriculum stage: data, loadable from YAML and printable as a table."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from curriculum_rl.curriculum.criteria import PromotionCriterion

# Algorithm settings a stage may change at its start. They persist into later stages until a
# later stage changes them again (the reference changed PPO settings late and kept them).
ALGO_OVERRIDE_KEYS = frozenset(
    {
        "lr",
        "clip_epsilon",
        "entropy_coeff",
        "critic_coeff",
        "gamma",
        "gae_lambda",
        "max_grad_norm",
        "steps_per_env",
        "minibatch_size",
        "sequence_length",
        "epochs",
    }
)


@dataclass
class Stage:
    """One step of a curriculum.

    Attributes:
        name: short, unique within the curriculum (e.g. ``rotate_T10``).
        params: the task's params dataclass instance in effect during this stage (complete).
        criterion: decides after each evaluation whether the stage is mastered.
        algo: algorithm overrides applied when the stage starts (see ``ALGO_OVERRIDE_KEYS``).
        transition: overrides of the run's ``StageTransition`` options for entering this stage
            (``reset_optimizer``, ``reset_normalizer``).
        description: free text shown in the stage table.
    """

    name: str
    params: Any
    criterion: PromotionCriterion
    algo: dict[str, Any] = field(default_factory=dict)
    transition: dict[str, bool] = field(default_factory=dict)
    description: str = ""

    def __post_init__(self) -> None:
        if not dataclasses.is_dataclass(self.params):
            raise TypeError(f"stage {self.name!r}: params must be a dataclass instance")
        unknown = set(self.algo) - ALGO_OVERRIDE_KEYS
        if unknown:
            raise ValueError(
                f"stage {self.name!r}: unknown algorithm override(s) {sorted(unknown)}; "
                f"allowed: {sorted(ALGO_OVERRIDE_KEYS)}"
            )
        unknown_t = set(self.transition) - {"reset_optimizer", "reset_normalizer"}
        if unknown_t:
            raise ValueError(
                f"stage {self.name!r}: unknown transition option(s) {sorted(unknown_t)}; "
                "allowed: reset_optimizer, reset_normalizer"
            )


def replace_params(params: Any, changes: Mapping[str, Any]) -> Any:
    """Return a copy of the params dataclass with ``changes``; unknown fields raise clearly."""
    names = {f.name for f in dataclasses.fields(params)}
    unknown = set(changes) - names
    if unknown:
        raise ValueError(
            f"unknown {type(params).__name__} field(s) {sorted(unknown)}; "
            f"known fields: {sorted(names)}"
        )
    converted = {k: _coerce(getattr(params, k), v) for k, v in changes.items()}
    return dataclasses.replace(params, **converted)


def _coerce(current: Any, value: Any) -> Any:
    # YAML gives lists where params use tuples (ranges); keep the params hashable and typed.
    if isinstance(value, list):
        return tuple(_coerce(None, v) for v in value)
    if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def params_diff(before: Any, after: Any) -> dict[str, Any]:
    """Fields whose value differs between two params instances of the same type."""
    return {
        f.name: getattr(after, f.name)
        for f in dataclasses.fields(after)
        if before is None or getattr(before, f.name) != getattr(after, f.name)
    }
