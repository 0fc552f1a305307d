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
from curriculum_rl_tasks.hand_pose.env import HandPoseEnv
from curriculum_rl_tasks.hand_pose.params import ASL_HIGH, ASL_LOW, MYOSUITE, PAPER
from curriculum_rl_tasks.hand_pose.plugin import PLUGIN
from curriculum_rl_tasks.myohand.free_hand_curricula import knob_ladder, promotion
from tests.helpers import compose
from tests.tasks.helpers import gymnasium_step, plugin_fixture

registered = plugin_fixture("hand_pose")


def test_plugin_declaration() -> None:
    assert PLUGIN.name == "hand_pose" and PLUGIN.primary_metric == "solved_fraction"
    assert PLUGIN.default_curriculum == "target_distance"
    assert set(PLUGIN.curricula) == {
        "target_distance", "init_distance", "tolerance", "target_pool", "half_range", "none"
    }  # fmt: skip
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


def test_init_distance_curriculum_moves_the_start_back_to_rest() -> None:
    stages = curricula.init_distance()
    assert [s.name for s in stages] == ["01_start_0.5", "02_start_0.65", "03_start_0.8", "04_final"]
    assert [s.params.init_distance for s in stages] == [0.5, 0.65, 0.8, 1.0]
    assert stages[-1].params == PAPER and isinstance(stages[-1].criterion, Never)
    assert all(isinstance(s.criterion, AnyOf) for s in stages[:-1])
    assert all(dataclasses.replace(s.params, init_distance=1.0) == PAPER for s in stages)
    assert [s.params.init_distance for s in curricula.init_distance([0.5, 1.0, 1.5])] == [0.5, 1]
    assert curricula.init_distance(final="myosuite")[-1].params == MYOSUITE


def test_tolerance_curriculum_tightens_to_the_final_threshold() -> None:
    stages = curricula.tolerance()
    assert [s.params.pose_threshold for s in stages] == [1.5, 1.25, 1.0, 0.8]
    assert [s.name for s in stages] == [
        "01_tolerance_1.5", "02_tolerance_1.25", "03_tolerance_1", "04_final"
    ]  # fmt: skip
    assert stages[-1].params == PAPER and isinstance(stages[-1].criterion, Never)
    assert all(isinstance(s.criterion, AnyOf) for s in stages[:-1])
    # Only the threshold changes: the control task's targets, start and reward throughout.
    assert all(dataclasses.replace(s.params, pose_threshold=0.8) == PAPER for s in stages)
    # Values that are not looser than the final task's are dropped; MyoSuite's final works too.
    short = curricula.tolerance(thresholds=[0.5, 0.8, 1.2])
    assert [s.params.pose_threshold for s in short] == [1.2, 0.8]
    myo = curricula.tolerance(final="myosuite")
    assert [s.params.pose_threshold for s in myo] == [1.5, 1.25, 1.0, 0.7]
    assert myo[-1].params == MYOSUITE
    with pytest.raises(ValueError, match="thresholds must be >= 0"):
        curricula.tolerance(thresholds=[-1.0, 1.2])


def test_target_pool_curriculum_grows_the_pool_then_draws_fresh() -> None:
    stages = curricula.target_pool()
    assert [s.name for s in stages] == ["01_pool_1", "02_pool_8", "03_pool_64", "04_final"]
    assert [s.params.target_pool for s in stages] == [1, 8, 64, 0]
    assert stages[-1].params == PAPER and isinstance(stages[-1].criterion, Never)
    assert all(isinstance(s.criterion, AnyOf) for s in stages[:-1])
    assert all(dataclasses.replace(s.params, target_pool=0) == PAPER for s in stages)
    assert curricula.target_pool(pools=[4], final="myosuite")[-1].params == MYOSUITE
    for bad in ([0, 8], [8, 4], [4, 4]):
        with pytest.raises(ValueError, match="pools must be rising"):
            curricula.target_pool(pools=bad)


def test_knob_ladder_direction_is_checked() -> None:
    with pytest.raises(ValueError, match="easier must be"):
        rule = promotion(0.5, 1, 0, 1)
        knob_ladder(PAPER, "pose_threshold", [1.0], "v", "t", "{}", "f", rule, easier="up")


def test_tolerance_stage_counts_looser_steps_as_solved() -> None:
    # A relaxed hand (zero excitation) from rest stays ~1.65 rad from the control task's
    # targets: part of its steps are solved at 1.8 rad, none at the final 0.8, and the reward's
    # solved term (-e + solved with the control task's weights) follows the same threshold.
    def relaxed_solved(threshold: float) -> float:
        env = HandPoseEnv(8, dataclasses.replace(PAPER, pose_threshold=threshold), seed=0)
        env.reset()
        for _ in range(100):
            result = env.step(np.full((8, 39), -1.0))
            e = np.linalg.norm(env.target - env.qpos, axis=1)
            np.testing.assert_allclose(result.reward, -e + (e < threshold), rtol=1e-5)
        assert np.asarray(result.truncated).all()
        return float(np.mean(result.episode["solved_fraction"]))

    assert relaxed_solved(0.8) == 0.0
    assert 0.3 < relaxed_solved(1.8) < 1.0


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
