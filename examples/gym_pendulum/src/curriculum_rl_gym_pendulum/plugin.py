"""A curriculum over a stock gymnasium MuJoCo env, declared in a few lines with ``gym_task``.

The task: balance ``InvertedDoublePendulum-v5`` for a whole 200-step episode when the reward's
survival bonus is small. The env pays ``healthy_reward`` per step alive minus a distance
penalty that is 0.64 even upright, so with a bonus of 0.7 a pendulum that is not yet balanced
well earns less by surviving than by falling at once: trained on that reward from scratch, the
policy learns to end its episodes. The ``survival_bonus`` curriculum starts at the env's own
bonus (10), where surviving always pays, and lowers it stage by stage to the final 0.7; the
balancing learnt early keeps paying under the final reward. A reward-weight schedule, passed to
the env as its constructor keyword ``healthy_reward``.
"""

from __future__ import annotations

from collections.abc import Sequence

from curriculum_rl import Stage
from curriculum_rl.gymnasium_task import (
    EpisodeMetric,
    GymEnvConfig,
    GymParams,
    KnobSpec,
    gym_task,
    schedule,
)
from curriculum_rl.gymnasium_task.plugin import RUN_CONFIG

# The final task's survival bonus per step (the env's default is 10).
FINAL_BONUS = 0.7
# Balancing for this many control steps (10 s at the env's 20 Hz) counts as success.
EPISODE_STEPS = 200

ENV = GymEnvConfig(
    id="InvertedDoublePendulum-v5",
    knobs={
        "healthy_reward": KnobSpec(via="kwarg", default=FINAL_BONUS),
        # the start-state spread, at the env's default; a knob for curricula of your own
        "reset_noise_scale": KnobSpec(via="kwarg", default=0.1),
    },
    success=EpisodeMetric(),  # survived: the episode reached EPISODE_STEPS without falling
    max_episode_steps=EPISODE_STEPS,
)


def survival_bonus(
    base_params: GymParams,
    bonuses: Sequence[float] = (10.0, 3.0, 1.5, FINAL_BONUS),
    threshold: float = 0.8,
    window: int = 2,
    min_frames: int = 0,
    max_frames: int | None = None,
) -> list[Stage]:
    """One stage per survival bonus, falling to the final task's; promote when ``success``
    (balanced for the whole episode) reaches ``threshold`` over ``window`` evaluations."""
    return schedule(
        base_params,
        {"healthy_reward": list(bonuses)},
        threshold=threshold,
        window=window,
        min_frames=min_frames,
        max_frames=max_frames,
    )


PLUGIN = gym_task(
    name="double_pendulum",
    description="MuJoCo's inverted double pendulum (gymnasium) balanced for a small survival bonus",
    env_config=ENV,
    curricula={"survival_bonus": survival_bonus},
    default_curriculum="survival_bonus",
    metric_descriptions={"success": f"balanced for all {EPISODE_STEPS} steps of the episode"},
    variants={
        "final": {"healthy_reward": FINAL_BONUS},
        "env_default": {"healthy_reward": 10.0},  # the bonus the env pays by default
    },
    # The gym task's PPO settings (they learn it in minutes on 2 CPU cores), with 32 evaluation
    # episodes and 1M frames in all.
    run_config={
        **RUN_CONFIG,
        "eval": {**RUN_CONFIG["eval"], "episodes": 32},
        "total_frames": 1_000_000,
    },
)
