"""The example point mass's sparse-reward knob and the curricula that carry it."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import require_pointmass


@pytest.fixture(autouse=True)
def _plugin():
    require_pointmass()


def _rewards(distance_weight: float, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from curriculum_rl_pointmass.env import PointMassEnv, PointMassParams

    params = PointMassParams(target_distance=0.05, distance_weight=distance_weight)
    env = PointMassEnv(4, params, seed=3)
    env.reset()
    result = env.step(action)
    return result.reward, env.step_record()["reward/distance"]


def test_distance_weight_scales_the_dense_term_and_zero_leaves_only_the_bonus():
    action = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    dense, dense_term = _rewards(1.0, action)
    half, half_term = _rewards(0.5, action)
    sparse, sparse_term = _rewards(0.0, action)
    np.testing.assert_allclose(half_term, 0.5 * dense_term)
    np.testing.assert_array_equal(sparse_term, 0.0)
    # Targets 0.05 m away lie inside the 0.1 m radius: the bonus (1) is paid in every env.
    np.testing.assert_allclose(sparse, 1.0)
    np.testing.assert_allclose(dense, 1.0 + dense_term, rtol=1e-6)


def test_the_knob_reaches_every_stage_and_the_final_tasks_match():
    from curriculum_rl_pointmass import curricula

    stages = curricula.distance(distance_weight=0.0)
    assert [s.params.distance_weight for s in stages] == [0.0, 0.0, 0.0]
    # `none` and `distance` end on the same task, so bench/ablation.py compares them.
    assert curricula.none(distance_weight=0.0)[-1].params == stages[-1].params
    assert curricula.none()[-1].params.distance_weight == 1.0
