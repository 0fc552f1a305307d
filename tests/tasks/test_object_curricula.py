"""The object tasks' curricula (``pen``, ``reorient``: myohand.object_curricula.task_curricula):
the SDS shape, the range-only ablation and no curriculum, each with the task's own ranges, and a
stage's knob reaching the env at its next reset."""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from curriculum_rl import TaskPlugin
from curriculum_rl.curriculum.criteria import AnyOf, Never
from curriculum_rl.run_objects import build_curriculum, resolve_env_config
from curriculum_rl_tasks.pen import curricula as pen_curricula
from curriculum_rl_tasks.pen.params import PAPER as PEN_PAPER
from curriculum_rl_tasks.pen.plugin import PLUGIN as PEN
from curriculum_rl_tasks.reorient import curricula as reorient_curricula
from curriculum_rl_tasks.reorient.params import PAPER as REORIENT_PAPER
from curriculum_rl_tasks.reorient.plugin import PLUGIN as REORIENT

PI = math.pi


def _pen_on_goal(obs: np.ndarray) -> bool:
    cos = np.einsum("ij,ij->i", obs[:, 32:35], obs[:, 35:38])  # pen axis . goal axis
    return cos == pytest.approx(np.ones(len(obs)), abs=1e-6)


def _die_on_goal(obs: np.ndarray) -> bool:
    return np.abs(obs[:, 60:63]).max() < 1e-6  # rot_err


@dataclass(frozen=True)
class Case:
    curricula: ModuleType
    plugin: TaskPlugin
    final: Any
    # The default SDS's two goal-rotation ranges (rad) and its stage names.
    small: float
    full: float
    sds_names: tuple[str, ...]
    range_only: tuple[float, ...]
    on_goal: Any


CASES = {
    "pen": Case(
        pen_curricula, PEN, PEN_PAPER, 0.5, 1.0,
        ("01_hold", "02_speed_0.5_rp", "03_speed_1_rp", "04_speed_0.5", "05_final"),
        (0.25, 0.5, 0.75, 1.0), _pen_on_goal,
    ),
    "reorient": Case(
        reorient_curricula, REORIENT, REORIENT_PAPER, PI / 8, PI / 4,
        ("01_hold", "02_speed_0.393_rp", "03_speed_0.785_rp", "04_speed_0.393", "05_final"),
        (PI / 16, PI / 8, 3 * PI / 16, PI / 4), _die_on_goal,
    ),
}  # fmt: skip


@pytest.fixture(params=sorted(CASES))
def case(request: pytest.FixtureRequest) -> Case:
    return CASES[request.param]


def test_sds_holds_first_then_grows_the_rotation_range(case: Case) -> None:
    stages = case.curricula.sds()
    assert tuple(s.name for s in stages) == case.sds_names
    hold, rp_small, rp_full, fixed_small, final = (s.params for s in stages)
    small, full = (-case.small, case.small), (-case.full, case.full)
    # Hold: start on the goal (intermediate orientations within the final range).
    assert hold.rsi_probability == 1.0 and hold.rsi_distance == (0.0, 0.0)
    assert hold.goal_rot == pytest.approx(full)
    # Then RSI partway between goal and start, growing range; then from the default start.
    assert rp_small.rsi_distance == (0.0, 1.0) and rp_small.goal_rot == pytest.approx(small)
    assert rp_full.rsi_probability == 1.0 and rp_full.goal_rot == pytest.approx(full)
    assert fixed_small.rsi_probability == 0.0 and fixed_small.goal_rot == pytest.approx(small)
    assert final == case.final
    assert all(isinstance(s.criterion, AnyOf) for s in stages[:-1])  # threshold or budget
    assert isinstance(stages[-1].criterion, Never)


def test_range_only_and_none(case: Case) -> None:
    stages = case.curricula.range_only()
    ranges = np.array([s.params.goal_rot for s in stages])
    assert ranges == pytest.approx(np.array([(-v, v) for v in case.range_only]))
    assert all(s.params.rsi_probability == 0.0 for s in stages)
    assert stages[-1].params == case.final
    (stage,) = case.curricula.none()
    assert stage.params == case.final and isinstance(stage.criterion, Never)


def test_curriculum_knob_reaches_the_env_at_reset(case: Case) -> None:
    plugin = case.plugin
    cur = build_curriculum(plugin, {"name": "default"})
    hold, small = cur.stages[0].params, cur.stages[3].params
    env = plugin.make_env(8, hold, resolve_env_config(plugin, {}), 0)
    try:
        obs = env.reset()
        assert all(p is hold for p in env.params) and env.rsi.all()
        assert case.on_goal(obs)  # the hold: the object starts on its goal
        env.set_params(small)
        env.reset(np.arange(8) < 4)
        assert all(p is small for p in env.params[:4]) and all(p is hold for p in env.params[4:])
        assert not env.rsi[:4].any() and np.abs(env.goal_euler[:4]).max() <= case.small
    finally:
        env.close()


def test_the_generators_belong_to_the_task_module(case: Case) -> None:
    # What a pickled plugin or its --help names (the task's curricula module).
    for name in ("sds", "range_only", "none"):
        generator = getattr(case.curricula, name)
        assert generator.__module__ == case.curricula.__name__ and generator.__qualname__ == name
        assert case.plugin.curricula[name] is generator
