"""The plugin object the ``curriculum_rl.tasks`` entry point points at."""

from __future__ import annotations

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_pointmass import curricula
from curriculum_rl_pointmass.env import PointMassEnv, PointMassEnvConfig, PointMassParams

PLUGIN = TaskPlugin(
    name="pointmass",
    description="2-D point mass reaching and holding a target; the distance grows by stage",
    params_type=PointMassParams,
    env_config_type=PointMassEnvConfig,
    env_type=PointMassEnv,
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
    # Settings that learn in minutes on 2 CPU cores: small networks, a larger learning rate and
    # minibatches than the Baoding reference (the core's defaults).
    run_config={
        "algo": {
            "lr": 1.0e-3,
            "gamma": 0.97,
            "gae_lambda": 0.95,
            "clip_epsilon": 0.2,
            "entropy_coeff": 0.0,
            "critic_coeff": 0.5,
            "max_grad_norm": 0.5,
            "epochs": 4,
            "steps_per_env": 50,
            "minibatch_size": 400,
            "sequence_length": 50,
            "lstm_hidden": 64,
            "mlp_hidden": [64, 64],
            "log_std_init": -0.5,
        },
        "collector": {"num_envs": 32, "rollout_length": 50},
        "eval": {"every_frames": 8000, "episodes": 32, "num_envs": 32},
        "checkpoint": {"every_frames": 48_000},
        "total_frames": 1_000_000,
    },
)
