"""The plugin object the ``curriculum_rl.tasks`` entry point points at."""

from __future__ import annotations

from pathlib import Path

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_pointmass import curricula
from curriculum_rl_pointmass.env import PointMassEnvConfig, PointMassParams, make_env

PLUGIN = TaskPlugin(
    name="pointmass",
    description="2-D point mass reaching and holding a target; the distance grows by stage",
    params_type=PointMassParams,
    env_config_type=PointMassEnvConfig,
    make_env=make_env,
    metrics=(
        MetricSpec("solved_fraction", "fraction of the episode's steps inside the target radius"),
        MetricSpec("final_distance", "distance to the target at the episode's end (m)", False),
    ),
    primary_metric="solved_fraction",
    curricula={
        "distance": curricula.distance,
        "budget": curricula.budget,
        "none": curricula.none,
    },
    default_curriculum="distance",
    variants={
        "far": PointMassParams(target_distance=1.0),
        "near": PointMassParams(target_distance=0.5),
    },
    # Rollout datasets for curriculum-rl-analyze: both distances in one file.
    recording_presets={"near_far": (("near", 50), ("far", 50))},
    config_dir=Path(__file__).parent / "conf",
)
