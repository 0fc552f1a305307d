"""The pen plugin: curricula, variants, configs and gymnasium ids.

The task contract runs in tests/tasks/test_contract.py (over every registered task).
"""

from __future__ import annotations

import gymnasium as gym

from curriculum_rl.run_objects import build_curriculum
from curriculum_rl_tasks.pen import GYM_IDS
from curriculum_rl_tasks.pen.params import MYOSUITE, PAPER
from curriculum_rl_tasks.pen.plugin import PLUGIN
from tests.helpers import compose
from tests.tasks.helpers import gymnasium_step, plugin_fixture

registered = plugin_fixture("pen")


def test_plugin_declaration() -> None:
    assert PLUGIN.name == "pen" and PLUGIN.primary_metric == "solved_fraction"
    assert PLUGIN.default_curriculum == "sds"
    assert set(PLUGIN.curricula) == {"sds", "range_only", "none"}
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
