"""The batched environment contract every task implements.

One object steps ``num_envs`` simulator instances itself and meets the policy once per step for
all of them, so per-step Python overhead is paid once per batch, not once per env. Arrays in and
out are numpy, first axis = env index.

Semantics (the TorchRL and gymnasium adapters rely on them):

* ``step`` never resets. An env whose episode ended (``terminated | truncated``) keeps its
  terminal observation until ``reset(mask)`` is called for it.
* ``set_params`` takes effect for each env at its next ``reset``: never mid-episode.
* ``StepResult.episode`` holds per-env episode statistics (``episode_return``,
  ``episode_length``, the task's metrics, ``unstable``, and an optional ``condition`` index for
  tasks with named conditions); a value is meaningful where that env's episode ended in this
  step. Metrics are aggregated per episode by the env itself, so each task defines them exactly
  (e.g. Baoding's solved fraction divides by the full 200 steps).
* A physics instability (MuJoCo warning, non-finite state) ends that env's episode with
  ``terminated=True`` and ``episode["unstable"]=1``; the returned observation is finite.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

# Episode statistics every env reports, besides its task metrics.
EPISODE_RETURN = "episode_return"
EPISODE_LENGTH = "episode_length"
UNSTABLE = "unstable"


@dataclass
class StepResult:
    """What ``BatchedEnv.step`` returns for all envs at once.

    Attributes:
        observation: ``[N, obs_dim]`` float32, the observation after the step.
        reward: ``[N]`` float32.
        terminated: ``[N]`` bool, the episode reached a terminal state (drop, instability).
        truncated: ``[N]`` bool, the episode hit its step limit.
        episode: name -> ``[N]`` float array of per-episode statistics, valid where done.
    """

    observation: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    episode: dict[str, np.ndarray] = field(default_factory=dict)


@runtime_checkable
class BatchedEnv(Protocol):
    """A batch of ``num_envs`` environments stepped together (see the module docstring)."""

    num_envs: int
    observation_size: int
    action_size: int
    max_episode_steps: int
    # Names of the task metrics reported in ``StepResult.episode`` (without the common ones).
    metric_names: tuple[str, ...]

    def seed(self, seed: int) -> None:
        """Re-seed every env's random generator deterministically from ``seed``."""

    def set_params(self, params: Any) -> None:
        """Set the task parameters used from each env's next episode start on."""

    def reset(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Start new episodes where ``mask`` is true (all if ``None``); return ``[N, obs]``."""

    def step(self, action: np.ndarray) -> StepResult:
        """Apply ``[N, act_dim]`` actions in ``[-1, 1]`` (clipped by the env) to every env."""

    def close(self) -> None:
        """Release simulator resources (threads, models)."""


@runtime_checkable
class InPlaceStepEnv(Protocol):
    """Optional: a :class:`BatchedEnv` that can step without building a :class:`StepResult`.

    The gymnasium view of one env uses it: at one env the result's copies and statistics are a
    noticeable share of a step, and it needs the statistics only when an episode ends.
    """

    obs: np.ndarray  # [N, obs_dim] float32, what StepResult.observation would copy
    terminated: np.ndarray  # [N] bool
    truncated: np.ndarray  # [N] bool

    def step_in_place(self, action: np.ndarray) -> np.ndarray:
        """``step`` returning only the rewards ``[N]``; the rest stays in the attributes above
        (valid until the next step or reset)."""

    def episode_stats(self) -> dict[str, np.ndarray]:
        """``StepResult.episode`` as of the last step."""


CONDITION = "condition"


def episode_keys(env: BatchedEnv) -> tuple[str, ...]:
    """All per-episode statistic names ``env`` reports, common ones first."""
    extra = (CONDITION,) if getattr(env, "has_conditions", False) else ()
    return (EPISODE_RETURN, EPISODE_LENGTH, UNSTABLE, *env.metric_names, *extra)


@runtime_checkable
class RecordableEnv(Protocol):
    """Optional: what a task exposes for rollout datasets (``curriculum_rl.analysis``).

    The recorder calls :meth:`step_record` after every ``step`` and :meth:`episode_record`
    before resetting an env whose episode ended. Arrays have the env index first.
    """

    def step_record(self) -> dict[str, np.ndarray]:
        """Per-step quantities of the last step, e.g. ``qpos``, ``qvel``, ``ctrl`` (the muscle
        excitations after the action mapping), ``muscle_act``, ``reward/<term>``."""

    def episode_record(self) -> dict[str, np.ndarray]:
        """The running episodes' task parameters, e.g. ``condition``, ``mass_1``, ``period``."""
