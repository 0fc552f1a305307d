"""The die plugin: curricula, variants, configs and gymnasium ids.

The task contract runs in tests/tasks/test_contract.py (over every registered task).
"""

from __future__ import annotations

import math

import gymnasium as gym
import pytest

from curriculum_rl.run_objects import build_curriculum, resolve_env_config
from curriculum_rl_tasks.reorient import GYM_IDS, curricula
from curriculum_rl_tasks.reorient.params import MYOSUITE_P1, MYOSUITE_P2, PAPER
from curriculum_rl_tasks.reorient.plugin import PLUGIN
from tests.helpers import compose
from tests.tasks.helpers import gymnasium_step, plugin_fixture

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
    assert dict(PLUGIN.recording_presets) == {"reorient": (("paper", 1000),)}


def test_paper_preset_is_the_lattice_task() -> None:
    assert PAPER.goal_pos == (0.0, 0.0) and PAPER.goal_rot == pytest.approx((-PI / 4, PI / 4))
    assert PAPER.weights == (2.0, 0.2, 100.0, 10.0, 1.0, 2.0, 0.0, 0.0, 0.0)
    assert (PAPER.pos_threshold, PAPER.rot_threshold, PAPER.drop_threshold) == (0.025, 0.262, 0.2)
    assert MYOSUITE_P1.weights[:2] == (100.0, 1.0) and not any(MYOSUITE_P1.weights[2:])
    assert (MYOSUITE_P2.size_change, MYOSUITE_P2.mass) == (0.007, (0.05, 0.25))
    with pytest.raises(ValueError):
        PAPER.__class__(rsi_distance=(0.5, 1.5))


def test_sds_takes_other_rotation_ranges() -> None:
    # The shared SDS and range-only shapes: tests/tasks/test_object_curricula.py.
    wider = curricula.sds(rotation_ranges=[0.2, 0.4, 0.785], threshold=0.5)
    assert len(wider) == 1 + 3 + 2 + 1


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
        assert gymnasium_step(env_id, 102)._pending == params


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
