"""The hand-reach plugin: curricula, variants, configs and the gymnasium id.

The task contract runs in tests/tasks/test_contract.py (over every registered task).
"""

from __future__ import annotations

from curriculum_rl.curriculum.criteria import AnyOf, Never
from curriculum_rl.run_objects import build_curriculum, resolve_env_config
from curriculum_rl_tasks.hand_reach import curricula
from curriculum_rl_tasks.hand_reach.env import BOX_HIGH, BOX_LOW
from curriculum_rl_tasks.hand_reach.params import MYOSUITE
from curriculum_rl_tasks.hand_reach.plugin import PLUGIN
from tests.helpers import compose
from tests.tasks.helpers import gymnasium_step, plugin_fixture

registered = plugin_fixture("hand_reach")


def test_plugin_declaration() -> None:
    assert PLUGIN.name == "hand_reach" and PLUGIN.primary_metric == "solved_fraction"
    assert PLUGIN.default_curriculum == "target_region"
    assert set(PLUGIN.curricula) == {"target_region", "none"}
    assert PLUGIN.variants == {"myosuite": MYOSUITE}
    assert [m.name for m in PLUGIN.metrics] == ["solved_fraction", "reach_error", "effort"]


def test_target_region_curriculum_grows_to_the_final_task() -> None:
    stages = curricula.target_region()
    assert [s.params.target_region for s in stages] == [0.1, 0.25, 0.4, 0.55, 0.7, 0.85, 1.0]
    assert stages[-1].params == MYOSUITE and isinstance(stages[-1].criterion, Never)
    assert all(isinstance(s.criterion, AnyOf) for s in stages[:-1])
    assert [s.params.target_region for s in curricula.target_region([0.5, 1.0, 2.0])] == [0.5, 1.0]
    assert curricula.none()[0].params == MYOSUITE


def test_curriculum_knob_reaches_the_env_at_reset() -> None:
    cur = build_curriculum(PLUGIN, {"name": "default"})
    first, last = cur.stages[0].params, cur.stages[-1].params
    env = PLUGIN.make_env(8, first, resolve_env_config(PLUGIN, {}), 0)
    try:
        env.reset()
        tip0 = env.scene.tip0.ravel()
        full = tip0 + (env.target - tip0) / first.target_region
        assert ((full >= BOX_LOW - 1e-9) & (full <= BOX_HIGH + 1e-9)).all()
        env.set_params(last)
        env.reset()
        assert ((env.target >= BOX_LOW - 1e-12) & (env.target <= BOX_HIGH + 1e-12)).all()
    finally:
        env.close()


def test_gymnasium_id(registered) -> None:
    assert gymnasium_step("curriculum_rl/HandReach-v0", 115)._pending == MYOSUITE


def test_hydra_configs(registered) -> None:
    cfg = compose(["task=hand_reach"])
    assert cfg.task.name == "hand_reach" and cfg.task.env.physics_threads == 2
    assert cfg.total_frames == 15_000_000 and cfg.eval.final_task
    stages = build_curriculum(PLUGIN, cfg.curriculum).stages
    assert stages[0].name == "01_region_0.1" and stages[-1].params == MYOSUITE
    cfg = compose(["task=hand_reach", "curriculum=target_region"])
    assert len(build_curriculum(PLUGIN, cfg.curriculum).stages) == 7
    cfg = compose(["task=hand_reach", "curriculum=none"])
    assert [s.params for s in build_curriculum(PLUGIN, cfg.curriculum).stages] == [MYOSUITE]
