"""The pen plugin: curricula, variants, configs and gymnasium ids.

The task contract runs in tests/tasks/test_contract.py (over every registered task).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from curriculum_rl.build import build_curriculum, resolve_env_config
from curriculum_rl.curriculum.criteria import AnyOf, Never
from curriculum_rl_tasks.pen import GYM_IDS, curricula
from curriculum_rl_tasks.pen.params import MYOSUITE, PAPER
from curriculum_rl_tasks.pen.plugin import PLUGIN
from tests.helpers import compose
from tests.tasks.helpers import plugin_fixture

registered = plugin_fixture("pen")


def test_plugin_declaration() -> None:
    assert PLUGIN.name == "pen" and PLUGIN.primary_metric == "solved_fraction"
    assert PLUGIN.default_curriculum == "sds"
    assert set(PLUGIN.curricula) == {"sds", "range_only", "none"}
    assert PLUGIN.variants == {"paper": PAPER, "myosuite": MYOSUITE}
    assert [m.name for m in PLUGIN.metrics] == [
        "solved_fraction", "success", "effort", "final_pos_dist", "final_rot_cos",
    ]  # fmt: skip
    conf = PLUGIN.config_dir
    assert (conf / "task" / "pen.yaml").read_text().startswith("# @package _global_")
    for name in ("sds", "range_only"):
        assert (conf / "curriculum" / f"{name}.yaml").is_file()
    assert dict(PLUGIN.recording_presets) == {"pen": (("paper", 1000),)}


def test_presets() -> None:
    assert PAPER.goal_rot == (-1.0, 1.0) and PAPER.rsi_probability == 0.0
    assert PAPER.weights == (0.0, 0.0, 100.0, 100.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert MYOSUITE.weights == (1.0, 1.0, 0.0, 0.0, 0.0, 5.0, 5.0, 10.0, 0.0)
    assert (PAPER.solved_cosine, PAPER.drop_threshold) == (0.95, 0.075)


def test_sds_holds_first_then_grows_the_rotation_range() -> None:
    stages = curricula.sds()
    assert [s.name for s in stages] == [
        "01_hold", "02_speed_0.5_rp", "03_speed_1_rp", "04_speed_0.5", "05_final",
    ]  # fmt: skip
    hold, rp_small, rp_full, fixed_small, final = (s.params for s in stages)
    assert hold.rsi_probability == 1.0 and hold.rsi_distance == (0.0, 0.0)
    assert hold.goal_rot == (-1.0, 1.0)
    assert rp_small.rsi_distance == (0.0, 1.0) and rp_small.goal_rot == (-0.5, 0.5)
    assert rp_full.goal_rot == (-1.0, 1.0) and rp_full.rsi_probability == 1.0
    assert fixed_small.rsi_probability == 0.0 and fixed_small.goal_rot == (-0.5, 0.5)
    assert final == PAPER
    assert all(isinstance(s.criterion, AnyOf) for s in stages[:-1])
    assert isinstance(stages[-1].criterion, Never)


def test_range_only_and_none() -> None:
    stages = curricula.range_only()
    assert [s.params.goal_rot for s in stages] == [
        (-0.25, 0.25),
        (-0.5, 0.5),
        (-0.75, 0.75),
        (-1.0, 1.0),
    ]
    assert stages[-1].params == PAPER
    assert curricula.none()[0].params == PAPER


def test_curriculum_knob_reaches_the_env_at_reset() -> None:
    cur = build_curriculum(PLUGIN, {"name": "default"})
    hold, small = cur.stages[0].params, cur.stages[3].params
    env = PLUGIN.make_env(8, hold, resolve_env_config(PLUGIN, {}), 0)
    try:
        obs = env.reset()
        cos = np.einsum("ij,ij->i", obs[:, 32:35], obs[:, 35:38])
        assert cos == pytest.approx(np.ones(8), abs=1e-6)  # the hold: on the goal
        env.set_params(small)
        env.reset(np.arange(8) < 4)
        assert all(p is small for p in env.params[:4]) and all(p is hold for p in env.params[4:])
        assert not env.rsi[:4].any() and np.abs(env.goal_euler[:4]).max() <= 0.5
    finally:
        env.close()


def test_gymnasium_ids(registered) -> None:
    assert set(GYM_IDS) <= set(gym.registry)
    env = gym.make("curriculum_rl/PenMyoSuite-v0", env_config={"episode_steps": 50})
    obs, _ = env.reset(seed=0)
    assert obs.shape == (83,) and env.action_space.shape == (39,)
    batched = env.unwrapped.batched
    assert batched._pending == MYOSUITE and batched.max_episode_steps == 50
    obs, reward, *_ = env.step(np.zeros(39, np.float32))
    assert np.isfinite(obs).all() and np.isfinite(reward)
    env.close()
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
