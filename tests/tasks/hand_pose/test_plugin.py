"""The hand-pose plugin: curricula, variants, configs and gymnasium ids.

The task contract runs in tests/tasks/test_contract.py (over every registered task).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from curriculum_rl.curriculum.criteria import AnyOf, Never
from curriculum_rl.run_objects import build_curriculum, resolve_env_config
from curriculum_rl_tasks.hand_pose import curricula
from curriculum_rl_tasks.hand_pose.params import ASL_HIGH, ASL_LOW, MYOSUITE, PAPER
from curriculum_rl_tasks.hand_pose.plugin import PLUGIN
from tests.helpers import compose
from tests.tasks.helpers import gymnasium_step, plugin_fixture

registered = plugin_fixture("hand_pose")


def test_plugin_declaration() -> None:
    assert PLUGIN.name == "hand_pose" and PLUGIN.primary_metric == "solved_fraction"
    assert PLUGIN.default_curriculum == "target_distance"
    assert set(PLUGIN.curricula) == {"target_distance", "half_range", "none"}
    assert PLUGIN.variants == {"myosuite": MYOSUITE, "paper": PAPER}
    assert [m.name for m in PLUGIN.metrics] == ["solved_fraction", "pose_error", "effort"]
    assert dict(PLUGIN.recording_presets) == {"control": (("paper", 1000),)}


def test_target_distance_curriculum_grows_to_the_final_task() -> None:
    stages = curricula.target_distance()
    distances = [s.params.target_distance for s in stages]
    assert distances == [0.1, 0.2, 0.35, 0.5, 0.75, 1.0]
    assert stages[-1].params == MYOSUITE and isinstance(stages[-1].criterion, Never)
    assert all(isinstance(s.criterion, AnyOf) for s in stages[:-1])  # threshold or budget
    assert all(s.params.start == "random" for s in stages)
    paper = curricula.target_distance(final="paper")
    assert [s.params.target_distance for s in paper] == [0.1, 0.2, 0.35, 0.5]
    assert paper[-1].params == PAPER
    assert all(dataclasses.replace(s.params, target_distance=0.5) == PAPER for s in paper)
    with pytest.raises(ValueError):
        curricula.target_distance(final="other")


def test_half_range_and_none() -> None:
    (stage,) = curricula.half_range()
    assert stage.params == PAPER
    assert curricula.none()[0].params == MYOSUITE
    assert curricula.none(final="paper")[0].params == PAPER


def test_curriculum_knob_reaches_the_env_at_reset() -> None:
    cur = build_curriculum(PLUGIN, {"name": "default"})
    first, last = cur.stages[0].params, cur.stages[-1].params
    env = PLUGIN.make_env(8, first, resolve_env_config(PLUGIN, {}), 0)
    lo, hi = np.array(ASL_LOW), np.array(ASL_HIGH)
    try:
        env.reset()
        assert all(p is first for p in env.params)
        step = env.target - env.start_qpos
        full = env.start_qpos + step / first.target_distance  # the full-range draw behind it
        assert ((full >= lo - 1e-9) & (full <= hi + 1e-9)).all()
        env.set_params(last)
        env.reset(np.arange(8) < 4)
        assert all(p is last for p in env.params[:4]) and all(p is first for p in env.params[4:])
        assert ((env.target[:4] >= lo - 1e-12) & (env.target[:4] <= hi + 1e-12)).all()
        assert (
            np.linalg.norm(step, axis=1).max()
            < np.linalg.norm(env.target[:4] - env.start_qpos[:4], axis=1).min()
        )
    finally:
        env.close()


def test_env_config_overrides() -> None:
    config = resolve_env_config(PLUGIN, {"observation": "proprio", "physics_threads": 2})
    assert config.observation == "proprio" and config.hand.collision == "none"
    with pytest.raises(Exception, match="observation"):
        resolve_env_config(PLUGIN, {"observation": "pixels"})


def test_gymnasium_ids(registered) -> None:
    for env_id, start in (
        ("curriculum_rl/HandPose-v0", "random"),
        ("curriculum_rl/HandPoseHalfRange-v0", "rest"),
    ):
        assert gymnasium_step(env_id, 108)._pending.start == start


def test_hydra_configs(registered) -> None:
    cfg = compose(["task=hand_pose"])
    assert cfg.task.name == "hand_pose" and cfg.task.env.physics_threads == 2
    assert cfg.total_frames == 20_000_000 and cfg.eval.final_task
    stages = build_curriculum(PLUGIN, cfg.curriculum).stages
    assert stages[0].name == "01_distance_0.1" and stages[-1].params == MYOSUITE
    cfg = compose(["task=hand_pose", "curriculum=half_range"])
    assert [s.params for s in build_curriculum(PLUGIN, cfg.curriculum).stages] == [PAPER]
    cfg = compose(["task=hand_pose", "+curriculum.params.final=paper"])
    assert build_curriculum(PLUGIN, cfg.curriculum).stages[-1].params == PAPER
