"""A curriculum over a stock gymnasium MuJoCo env, declared in a few lines with ``gym_task``.

The task: balance ``InvertedDoublePendulum-v5`` for a whole episode from start states spread
by ``reset_noise_scale`` (uniform joint-angle noise, Gaussian velocity noise of that scale; the
env's own default is 0.1). The final task uses a wide spread; the ``start_noise`` curriculum
starts near upright and widens it stage by stage, the static-to-dynamic idea of the SDS
curriculum on a toy: first hold where it is easy, then recover from ever harder starts.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from curriculum_rl import Stage
from curriculum_rl.gymnasium_task import (
    EpisodeMetric,
    GymEnvConfig,
    GymParams,
    KnobSpec,
    gym_task,
    schedule,
)

# The final task's start-state spread.
FINAL_NOISE = 0.3
# Balancing for this many control steps (10 s at the env's 20 Hz) counts as success.
EPISODE_STEPS = 200

ENV = GymEnvConfig(
    id="InvertedDoublePendulum-v5",
    knobs={"reset_noise_scale": KnobSpec(via="kwarg", default=FINAL_NOISE)},
    success=EpisodeMetric(),  # survived: the episode reached EPISODE_STEPS without falling
    max_episode_steps=EPISODE_STEPS,
)


def start_noise(
    base_params: GymParams,
    levels: Sequence[float] = (0.05, 0.1, 0.2, FINAL_NOISE),
    threshold: float = 0.8,
    window: int = 2,
    min_frames: int = 0,
    max_frames: int | None = None,
) -> list[Stage]:
    """One stage per start-state spread; promote when ``success`` (balanced for the whole
    episode) reaches ``threshold`` over ``window`` evaluations."""
    return schedule(
        base_params,
        {"reset_noise_scale": list(levels)},
        threshold=threshold,
        window=window,
        min_frames=min_frames,
        max_frames=max_frames,
    )


PLUGIN = gym_task(
    name="double_pendulum",
    description="MuJoCo's inverted double pendulum (gymnasium) balanced from wide start states",
    env_config=ENV,
    curricula={"start_noise": start_noise},
    default_curriculum="start_noise",
    metric_descriptions={"success": f"balanced for all {EPISODE_STEPS} steps of the episode"},
    variants={
        "final": {"reset_noise_scale": FINAL_NOISE},
        "default_env": {"reset_noise_scale": 0.1},
    },
    config_dir=Path(__file__).parent / "conf",
)
