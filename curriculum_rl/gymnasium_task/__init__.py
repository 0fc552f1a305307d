"""Any gymnasium environment as a curriculum task: the built-in ``gym`` task, and
:func:`gym_task` for packages that declare their own (see ``examples/gym_pendulum``)."""

from curriculum_rl.gymnasium_task.config import EpisodeMetric, GymEnvConfig, KnobSpec
from curriculum_rl.gymnasium_task.params import GymParams
from curriculum_rl.gymnasium_task.plugin import gym_task, none, schedule

__all__ = [
    "EpisodeMetric",
    "GymEnvConfig",
    "GymParams",
    "KnobSpec",
    "gym_task",
    "none",
    "schedule",
]
