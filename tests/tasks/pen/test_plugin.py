"""The pen plugin: curricula, variants, configs and gymnasium ids.

The task contract runs in tests/tasks/test_contract.py (over every registered task).
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym

from curriculum_rl.run_objects import build_curriculum
from curriculum_rl_tasks.pen import GYM_IDS, curricula
from curriculum_rl_tasks.pen.params import MYOSUITE, PAPER
from curriculum_rl_tasks.pen.plugin import PLUGIN
from tests.helpers import compose
from tests.tasks.helpers import gymnasium_step, plugin_fixture

registered = plugin_fixture("pen")


def test_plugin_declaration() -> None:
    assert PLUGIN.name == "pen" and PLUGIN.primary_metric == "solved_fraction"
    assert PLUGIN.default_curriculum == "sds"
    assert set(PLUGIN.curricula) == {"sds", "range_only", "goal_distance", "none"}
    assert PLUGIN.variants == {"paper": PAPER, "myosuite": MYOSUITE}
    assert [m.name for m in PLUGIN.metrics] == [
        "solved_fraction", "success", "effort", "final_pos_dist", "final_rot_cos",
    ]  # fmt: skip
    assert dict(PLUGIN.recording_presets) == {"pen": (("paper", 1000),)}


def test_presets() -> None:
    assert PAPER.goal_rot == (-1.0, 1.0) and PAPER.rsi_probability == 0.0
    assert PAPER.weights == (0.0, 0.0, 100.0, 100.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert MYOSUITE.weights == (1.0, 1.0, 0.0, 0.0, 0.0, 5.0, 5.0, 10.0, 0.0)
    assert (PAPER.solved_cosine, PAPER.drop_threshold) == (0.95, 0.075)


def test_gymnasium_ids(registered) -> None:
    assert set(GYM_IDS) <= set(gym.registry)
    batched = gymnasium_step("curriculum_rl/PenMyoSuite-v0", 83, env_config={"episode_steps": 50})
    assert batched._pending == MYOSUITE and batched.max_episode_steps == 50
    env = gym.make("curriculum_rl/Pen-v0")
    assert env.unwrapped.batched.max_episode_steps == 100
    env.close()


def test_hydra_configs(registered) -> None:
    cfg = compose(["task=pen"])
    assert cfg.task.name == "pen" and cfg.task.env.physics_threads == 2
    stages = build_curriculum(PLUGIN, cfg.curriculum).stages
    assert stages[0].name == "01_hold" and stages[-1].params == PAPER
    cfg = compose(["task=pen", "curriculum=range_only"])
    assert len(build_curriculum(PLUGIN, cfg.curriculum).stages) == 4


def test_goal_distance_curriculum() -> None:
    """A hold of the lying pen, goals growing from its default orientation, the paper's task."""
    stages = curricula.goal_distance()
    assert [s.name for s in stages] == [
        "01_goal_0", "02_goal_0.25", "03_goal_0.5", "04_goal_0.75", "05_final",
    ]  # fmt: skip
    assert [s.params.goal_distance for s in stages] == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert stages[-1].params == PAPER
    assert all(dataclasses.replace(s.params, goal_distance=1.0) == PAPER for s in stages)
    rule = stages[0].criterion
    assert "eval/solved_fraction >= 0.6" in rule.describe() and "3M frames" in rule.describe()
    short = curricula.goal_distance(distances=[0.5, 1.0, 2.0], min_frames=1000, max_frames=2000)
    assert [s.params.goal_distance for s in short] == [0.5, 1.0]
