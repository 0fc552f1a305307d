"""The Baoding task plugin (entry point ``baoding`` in ``curriculum_rl.tasks``)."""

from __future__ import annotations

import dataclasses

from curriculum_rl import MetricSpec, TaskPlugin
from curriculum_rl_tasks.baoding import curricula
from curriculum_rl_tasks.baoding.env import BaodingEnv
from curriculum_rl_tasks.baoding.params import (
    CONDITION_NAMES,
    PHASE_1,
    PHASE_2,
    BaodingEnvConfig,
    BaodingParams,
)
from curriculum_rl_tasks.baoding.render import render
from curriculum_rl_tasks.myohand.hand_env import hand_run_config

# Baoding-SV (small variations), the analysis datasets' and the reference CSI's setting:
# Phase I physics with ball size U(0.020, 0.022) m and mass U(0.14, 0.16) kg, one direction.
_SV = dataclasses.replace(PHASE_1, ball_radius=(0.020, 0.022), ball_mass=(0.14, 0.16))

VARIANTS = {
    "P1": PHASE_1,
    "P2": PHASE_2,
    "SV_ccw": dataclasses.replace(_SV, task="ccw"),
    "SV_cw": dataclasses.replace(_SV, task="cw"),
    "LV": PHASE_2,  # Baoding-LV: the Phase II variations
}

PLUGIN = TaskPlugin(
    name="baoding",
    description="two Baoding balls rotated in the MyoHand's palm (MyoChallenge 2022, 39 muscles)",
    params_type=BaodingParams,
    env_config_type=BaodingEnvConfig,
    env_type=BaodingEnv,
    metrics=(
        MetricSpec(
            "solved_fraction", "fraction of the 200 steps with both balls on target (Eq. 1)"
        ),
        MetricSpec("effort", "mean over steps of ||muscle activation|| / 39", False),
    ),
    primary_metric="solved_fraction",
    curricula={
        "sds": curricula.sds,
        "location_only": curricula.location_only,
        "speed_only": curricula.speed_only,
        "none": curricula.none,
    },
    default_curriculum="sds",
    variants=VARIANTS,
    condition_names=CONDITION_NAMES,
    render=render,
    # The reference's PPO settings; evaluation every 100k frames on 20 episodes feeds promotion.
    run_config=hand_run_config(total_frames=300_000_000),
)
