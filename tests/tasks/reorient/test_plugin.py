"""The die plugin: curricula, variants, configs and gymnasium ids.

The task contract runs in tests/tasks/test_contract.py (over every registered task).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from curriculum_rl.build import build_curriculum, resolve_env_config
from curriculum_rl.curriculum.criteria import AnyOf, Never
from curriculum_rl_tasks.reorient import GYM_IDS, curricula
from curriculum_rl_tasks.reorient.params import MYOSUITE_P1, MYOSUITE_P2, PAPER
from curriculum_rl_tasks.reorient.plugin import PLUGIN
from tests.helpers import compose
from tests.tasks.helpers import plugin_fixture

PI = math.pi

registered = plugin_fixture("reorient")


def test_plugin_declaration() -> None:
    assert PLUGIN.name == "reorient" and PLUGIN.primary_metric == "solved_fraction"
    assert PLUGIN.default_curriculum == "sds"
    assert set(PLUGIN.curricula) == {"sds", "range_only", "none"}
    assert PLUGIN.variants == {"paper": PAPER, "P1": MYOSUITE_P1, "P2": MYOSUITE_P2}
    assert [m.name for m in PLUGIN.metrics] == [
        "solved_fraction", "success", "effort", "final_pos_dist", "final_rot_dist",
    ]  # fmt: skip
    conf = PLUGIN.config_dir
    assert (conf / "task" / "reorient.yaml").read_text().startswith("# @package _global_")
    for name in ("sds", "range_only"):  # `none` and `default` are the core's
        assert (conf / "curriculum" / f"{name}.yaml").is_file()
    assert dict(PLUGIN.recording_presets) == {"reorient": (("paper", 1000),)}


def test_paper_preset_is_the_lattice_task() -> None:
    assert PAPER.goal_pos == (0.0, 0.0) and PAPER.goal_rot == pytest.approx((-PI / 4, PI / 4))
    assert PAPER.weights == (2.0, 0.2, 100.0, 10.0, 1.0, 2.0, 0.0, 0.0, 0.0)
    assert (PAPER.pos_threshold, PAPER.rot_threshold, PAPER.drop_threshold) == (0.025, 0.262, 0.2)
    assert MYOSUITE_P1.weights[:2] == (100.0, 1.0) and not any(MYOSUITE_P1.weights[2:])
    assert (MYOSUITE_P2.size_change, MYOSUITE_P2.mass) == (0.007, (0.05, 0.25))
    with pytest.raises(ValueError):
        PAPER.__class__(rsi_distance=(0.5, 1.5))


def test_sds_holds_first_then_grows_the_rotation_range() -> None:
    stages = curricula.sds()
    assert [s.name for s in stages] == [
        "01_hold", "02_speed_0.393_rp", "03_speed_0.785_rp", "04_speed_0.393", "05_final",
    ]  # fmt: skip
    hold, rp_small, rp_full, fixed_small, final = (s.params for s in stages)
    # Hold: start on the goal (intermediate orientations within the final range).
    assert hold.rsi_probability == 1.0 and hold.rsi_distance == (0.0, 0.0)
    assert hold.goal_rot == pytest.approx((-PI / 4, PI / 4))
    # Then RSI partway between goal and start, growing range; then from the default start.
    assert rp_small.rsi_distance == (0.0, 1.0) and rp_small.goal_rot == pytest.approx(
        (-PI / 8, PI / 8)
    )
    assert rp_full.rsi_probability == 1.0 and rp_full.goal_rot == pytest.approx((-PI / 4, PI / 4))
    assert fixed_small.rsi_probability == 0.0 and fixed_small.goal_rot == pytest.approx(
        (-PI / 8, PI / 8)
    )
    assert final == PAPER
    assert all(isinstance(s.criterion, AnyOf) for s in stages[:-1])  # threshold or budget
    assert isinstance(stages[-1].criterion, Never)
    wider = curricula.sds(rotation_ranges=[0.2, 0.4, 0.785], threshold=0.5)
    assert len(wider) == 1 + 3 + 2 + 1


def test_range_only_and_none() -> None:
    stages = curricula.range_only()
    assert [s.params.goal_rot[1] for s in stages] == pytest.approx(
        [PI / 16, PI / 8, 3 * PI / 16, PI / 4]
    )
    assert all(s.params.rsi_probability == 0.0 for s in stages)
    assert stages[-1].params == PAPER
    (stage,) = curricula.none()
    assert stage.params == PAPER and isinstance(stage.criterion, Never)


def test_curriculum_knob_reaches_the_env_at_reset() -> None:
    cur = build_curriculum(PLUGIN, {"name": "default"})
    hold, small = cur.stages[0].params, cur.stages[3].params
    env = PLUGIN.make_env(8, hold, resolve_env_config(PLUGIN, {}), 0)
    try:
        obs = env.reset()
        assert all(p is hold for p in env.params) and env.rsi.all()
        rot_err = obs[:, 60:63]
        assert np.abs(rot_err).max() < 1e-6  # the hold: the die starts on its goal
        env.set_params(small)
        env.reset(np.arange(8) < 4)
        assert all(p is small for p in env.params[:4]) and all(p is hold for p in env.params[4:])
        assert not env.rsi[:4].any() and np.abs(env.goal_euler[:4]).max() <= PI / 8
    finally:
        env.close()


def test_env_config_overrides() -> None:
    config = resolve_env_config(PLUGIN, {"observation": "proprio", "physics_threads": 2})
    assert config.observation == "proprio" and config.hand.collision == "legacy"
    assert config.frame_skip == 5 and config.episode_steps == 150
    with pytest.raises(Exception, match="observation"):
        resolve_env_config(PLUGIN, {"observation": "pixels"})


def test_gymnasium_ids(registered) -> None:
    assert set(GYM_IDS) <= set(gym.registry)
    for env_id, params in (
        ("curriculum_rl/Reorient-v0", PAPER),
        ("curriculum_rl/ReorientP2-v0", MYOSUITE_P2),
    ):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=0)
        assert obs.shape == (102,) and env.action_space.shape == (39,)
        assert env.unwrapped.batched._pending == params
        obs, reward, terminated, truncated, info = env.step(np.zeros(39, np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward)
        env.close()


def test_hydra_configs(registered) -> None:
    cfg = compose(["task=reorient"])
    assert cfg.task.name == "reorient" and cfg.task.env.physics_threads == 2
    assert cfg.total_frames == 20_000_000 and cfg.eval.final_task
    stages = build_curriculum(PLUGIN, cfg.curriculum).stages
    assert stages[0].name == "01_hold" and stages[-1].params == PAPER
    cfg = compose(["task=reorient", "curriculum=sds", "curriculum.params.threshold=0.5"])
    stages = build_curriculum(PLUGIN, cfg.curriculum).stages
    assert len(stages) == 5 and stages[0].criterion.criteria[0].threshold == 0.5
    cfg = compose(["task=reorient", "curriculum=range_only"])
    assert build_curriculum(PLUGIN, cfg.curriculum).stages[0].name == "01_speed_0.196"
    cfg = compose(["task=reorient", "curriculum=none"])
    assert [s.params for s in build_curriculum(PLUGIN, cfg.curriculum).stages] == [PAPER]
