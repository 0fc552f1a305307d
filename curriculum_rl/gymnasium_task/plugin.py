"""Any gymnasium environment as a curriculum task: the built-in ``gym`` task and its factory.

``curriculum-rl task=gym task.env.id=InvertedDoublePendulum-v5 \\
    '+task.env.knobs.reset_noise_scale={via: kwarg, default: 0.1}' \\
    curriculum=schedule 'curriculum.params.knobs={reset_noise_scale: [0.02, 0.05, 0.1]}'``

A package that wants its own task name, curricula and defaults builds its plugin with
:func:`gym_task` (see ``examples/gym_pendulum``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from curriculum_rl.curriculum.generators import (
    PromotionDefaults,
    single_stage,
    stages_from_entries,
)
from curriculum_rl.curriculum.stage import Stage, replace_params
from curriculum_rl.gymnasium_task.config import GymEnvConfig, check_config
from curriculum_rl.gymnasium_task.env import GymBatchedEnv
from curriculum_rl.gymnasium_task.params import GymParams, default_params
from curriculum_rl.registry import MetricSpec, StageGenerator, TaskPlugin


def none(base_params: GymParams) -> list[Stage]:
    """No curriculum: every knob at its default (the task itself) from the start."""
    return single_stage("final", base_params)


def schedule(
    base_params: GymParams,
    knobs: Mapping[str, Sequence[Any]],
    threshold: float = 0.8,
    final_threshold: float | None = None,
    window: int = 3,
    min_frames: int = 0,
    max_frames: int | None = None,
) -> list[Stage]:
    """One stage per position of the knobs' value lists; promote on the eval success metric.

    Args:
        base_params: the knobs' defaults (given by the core).
        knobs: knob name -> its value in each stage (all lists of one length; the last values
            are the final task).
        threshold: mean eval ``success`` over ``window`` evaluations that promotes a stage.
        final_threshold: the same for the last stage (default: ``threshold``).
        window: evaluations averaged.
        min_frames: frames a stage trains before it can be promoted.
        max_frames: frame budget after which a stage is promoted anyway (``None``: no limit).
    """
    if not knobs:
        raise ValueError(
            "curriculum.params.knobs is empty: give {knob name: [one value per stage]}"
        )
    lengths = {name: len(values) for name, values in knobs.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"schedule: the knobs' value lists differ in length: {lengths}")
    count = next(iter(lengths.values()))
    promotion = PromotionDefaults("eval/success", threshold, window, min_frames, max_frames)
    entries = []
    for i in range(count):
        values = {name: knobs[name][i] for name in knobs}
        entry: dict[str, Any] = {
            "name": f"{i + 1:02d}_"
            + "_".join(
                f"{k}_{v:g}" if isinstance(v, float) else f"{k}_{v}" for k, v in values.items()
            ),
            "params": values,
        }
        if i == count - 1 and final_threshold is not None:
            entry["promote"] = {"threshold": final_threshold}
        entries.append(entry)
    return stages_from_entries(entries, base_params, promotion)


def gym_task(
    name: str,
    description: str,
    env_config: GymEnvConfig | None = None,
    curricula: Mapping[str, StageGenerator] | None = None,
    default_curriculum: str = "none",
    metric_descriptions: Mapping[str, str] | None = None,
    variants: Mapping[str, Any] | None = None,
    run_config: Mapping[str, Any] | None = None,
) -> TaskPlugin:
    """A task plugin over a gymnasium env.

    Args:
        name: the task name (``task=<name>``).
        description: one line for ``--list-tasks``.
        env_config: the defaults of ``task.env`` (env id, knobs, metrics).
        curricula: name -> stage generator; added to the built-in ``none`` and ``schedule``.
            A generator with a ``base_params`` parameter receives the knobs' defaults.
        default_curriculum: the curriculum of ``curriculum=default``.
        metric_descriptions: one line per metric name, for the help pages.
        variants: named knob values to evaluate on (``evaluate.on=<variant>``), as mappings
            ``{knob: value}``, turned into params of ``env_config``'s knobs.
        run_config: the task's run settings (``algo``, ``collector``, ``eval``, ...; see
            :attr:`~curriculum_rl.registry.TaskPlugin.run_config`); default: the core's.
    """
    config = env_config or GymEnvConfig()
    check_config(config)
    descriptions = dict(metric_descriptions or {})
    base = default_params(config.knobs)
    return TaskPlugin(
        name=name,
        description=description,
        params_type=GymParams,
        env_config_type=GymEnvConfig,
        env_type=GymBatchedEnv,
        metrics=(
            MetricSpec(
                "success", descriptions.get("success", "the task's success (task.env.success)")
            ),
            *(MetricSpec(n, descriptions.get(n, f"task.env.metrics.{n}")) for n in config.metrics),
        ),
        primary_metric="success",
        curricula={"none": none, "schedule": schedule, **dict(curricula or {})},
        default_curriculum=default_curriculum,
        variants={k: replace_params(base, v) for k, v in (variants or {}).items()},
        run_config=dict(run_config or {}),
        env_config_default=config,
        default_params=lambda env_config: default_params(env_config.knobs),
    )


# Generic continuous-control PPO settings, not the Baoding reference's: small networks, a larger
# learning rate and minibatches.
RUN_CONFIG = {
    "algo": {
        "lr": 3.0e-4,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "clip_epsilon": 0.2,
        "entropy_coeff": 0.0,
        "critic_coeff": 0.5,
        "max_grad_norm": 0.5,
        "epochs": 10,
        "steps_per_env": 128,
        "minibatch_size": 512,
        "sequence_length": 32,
        "lstm_hidden": 64,
        "mlp_hidden": [64, 64],
        "log_std_init": -0.5,
    },
    "collector": {"num_envs": 16, "rollout_length": 128},
    "eval": {"every_frames": 20_480, "episodes": 16, "num_envs": 16, "final_task": True},
    "checkpoint": {"every_frames": 204_800},
    "total_frames": 2_000_000,
}

PLUGIN = gym_task(
    name="gym",
    description="any registered gymnasium env (task.env.id) with curriculum knobs "
    "(task.env.knobs: constructor keywords, reset options or attributes)",
    run_config=RUN_CONFIG,
)
