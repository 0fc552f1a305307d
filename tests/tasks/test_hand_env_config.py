"""The MyoHand tasks' env configs: one base (HandEnvConfig), each task's defaults, CLI overrides;
the params type their envs take."""

from __future__ import annotations

import dataclasses

import pytest

from curriculum_rl import load_task
from curriculum_rl.config.errors import ConfigError
from curriculum_rl.run_objects import resolve_env_config
from curriculum_rl_tasks.myohand import hand_spec
from curriculum_rl_tasks.myohand.hand_env import HandEnvConfig

HAND_FIELDS = (
    "observation", "action_mapping", "physics_threads", "frame_skip", "episode_steps",
    "hand_inertia_floor", "hand_collision", "hand_skin_solimp", "hand_lunate_phantom_mass",
    "hand_legacy_placement", "hand_legacy_radius_inertia", "hand_legacy_kinematics",
)  # fmt: skip
# Per task: (frame_skip, episode_steps, hand build, extra fields with their defaults).
TASKS = {
    "baoding": (10, 200, hand_spec.LEGACY, {"rsi": "reference", "ball_physics": "reference_2022"}),
    "hand_pose": (10, 100, hand_spec.COMPOSED, {}),
    "hand_reach": (10, 100, hand_spec.COMPOSED, {}),
    "pen": (5, 100, hand_spec.LEGACY, {"object_hinge_armature": 1e-6}),
    "reorient": (5, 150, hand_spec.LEGACY, {"object_hinge_armature": 1e-6}),
}


@pytest.mark.parametrize("task", sorted(TASKS))
def test_defaults(task: str) -> None:
    frame_skip, episode_steps, hand, extra = TASKS[task]
    config = resolve_env_config(load_task(task), {})
    assert isinstance(config, HandEnvConfig)
    assert [f.name for f in dataclasses.fields(config)] == [*HAND_FIELDS, *extra]
    assert (config.observation, config.action_mapping, config.physics_threads) == (
        "joints", "sigmoid", 1
    )  # fmt: skip
    assert (config.frame_skip, config.episode_steps) == (frame_skip, episode_steps)
    assert config.hand == hand
    assert {k: getattr(config, k) for k in extra} == extra


@pytest.mark.parametrize("task", sorted(TASKS))
def test_cli_overrides_and_validation(task: str) -> None:
    plugin = load_task(task)
    config = resolve_env_config(
        plugin,
        {"physics_threads": 2, "hand_collision": "palm", "hand_skin_solimp": [0.9, 0.95, 0.001]},
    )
    assert config.physics_threads == 2 and config.hand.collision == "palm"
    assert config.hand_skin_solimp == (0.9, 0.95, 0.001)  # YAML lists arrive as tuples
    for bad, message in (
        ({"observation": "pixels"}, "observation must be 'joints' or 'proprio'"),
        ({"action_mapping": "cubic"}, "action_mapping must be 'sigmoid' or 'linear'"),
        ({"hand_collision": "some"}, "hand_collision must be one of"),
        ({"frame_skip": 0}, "must be >= 1"),
    ):
        with pytest.raises(ValueError, match=message):
            resolve_env_config(plugin, bad)
    with pytest.raises(ConfigError, match="task.env keys"):
        resolve_env_config(plugin, {"hand_colision": "palm"})
    if task == "baoding":
        for bad, message in (
            ({"rsi": "settle"}, "rsi must be one of"),
            ({"ball_physics": "recompiled"}, "ball_physics must be one of"),
        ):
            with pytest.raises(ValueError, match=message):
                resolve_env_config(plugin, bad)
    if "object_hinge_armature" in TASKS[task][3]:
        with pytest.raises(ValueError, match="object_hinge_armature must be >= 0"):
            resolve_env_config(plugin, {"object_hinge_armature": -1.0})


@pytest.mark.parametrize("task", sorted(TASKS))
def test_set_params_takes_only_the_tasks_params_type(task: str) -> None:
    # When set_params takes effect (episode starts only): tests/tasks/test_contract.py.
    plugin = load_task(task)
    env = plugin.make_env(1, plugin.base_params(), resolve_env_config(plugin, {}), 0)
    try:
        for wrong in (object(), {"task": "hold"}):
            with pytest.raises(TypeError, match=f"params must be {plugin.params_type.__name__}"):
                env.set_params(wrong)
    finally:
        env.close()
