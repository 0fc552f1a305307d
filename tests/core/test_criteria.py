"""Promotion criteria: thresholds with windows and minimum frames, plateau, budgets, composites."""

from __future__ import annotations

import pytest

from curriculum_rl import (
    AllOf,
    AnyOf,
    FrameBudget,
    MetricThreshold,
    Never,
    Plateau,
    criterion_from_config,
)

M = "eval/solved_fraction"


def feed(criterion, values, frames=10**9):
    return [criterion.update({M: v}, frames).promote for v in values]


def test_threshold_needs_a_full_window_whose_mean_crosses():
    c = MetricThreshold(M, 0.8, window=3)
    assert feed(c, [0.9, 0.9]) == [False, False]  # window not full yet
    assert feed(c, [0.5]) == [False]  # mean (0.9+0.9+0.5)/3 < 0.8
    # (.9, .5, .9) and (.5, .9, .9) average 0.77; the third 0.9 pushes 0.5 out of the window
    assert feed(c, [0.9, 0.9, 0.9]) == [False, False, True]


def test_threshold_respects_min_frames_and_reports_its_reason():
    c = MetricThreshold(M, 0.5, min_frames=1000)
    assert not c.update({M: 0.9}, 999).promote
    decision = c.update({M: 0.9}, 1000)
    assert decision.promote and decision.metric == M and decision.value == pytest.approx(0.9)
    assert "0.9" in decision.reason and ">=" in decision.reason


def test_threshold_min_mode_and_missing_or_nan_metric_are_ignored():
    c = MetricThreshold("eval/final_distance", 0.1, mode="min")
    assert not c.update({}, 0).promote
    assert not c.update({"eval/final_distance": float("nan")}, 0).promote
    assert c.update({"eval/final_distance": 0.05}, 0).promote


def test_plateau_counts_evaluations_without_improvement():
    c = Plateau(M, patience=2, min_delta=0.01)
    assert feed(c, [0.1, 0.5, 0.505, 0.5]) == [False, False, False, True]


def test_frame_budget_and_composites():
    assert not FrameBudget(100).update({}, 99).promote
    assert FrameBudget(100).update({}, 100).promote
    either = AnyOf([MetricThreshold(M, 0.9), FrameBudget(500)])
    assert not either.update({M: 0.1}, 100).promote
    assert "frame budget" in either.update({M: 0.1}, 500).reason
    both = AllOf([MetricThreshold(M, 0.5), FrameBudget(500)])
    assert not both.update({M: 0.9}, 100).promote
    assert both.update({M: 0.9}, 600).promote
    assert not Never().update({M: 1.0}, 10**12).promote


def test_composites_feed_every_child_so_windows_stay_in_step():
    threshold = MetricThreshold(M, 0.5, window=2)
    either = AnyOf([FrameBudget(0), threshold])
    either.update({M: 0.9}, 0)  # the budget fires first, the threshold still sees the value
    assert list(threshold.state_dict()["values"]) == [0.9]


@pytest.mark.parametrize(
    "criterion",
    [
        MetricThreshold(M, 0.8, window=3),
        Plateau(M, patience=3),
        AnyOf([MetricThreshold(M, 0.8, window=2), FrameBudget(10)]),
    ],
)
def test_state_dict_round_trip_continues_identically(criterion):
    import copy

    history = [0.2, 0.6, 0.7]
    for v in history:
        criterion.update({M: v}, 5)
    restored = copy.deepcopy(criterion)
    restored.reset()
    restored.load_state_dict(criterion.state_dict())
    future = [0.85, 0.9, 0.7, 0.95, 0.95]
    assert feed(restored, future, 5) == feed(criterion, future, 5)


def test_criterion_from_config_builds_nested_criteria_and_rejects_bad_input():
    c = criterion_from_config(
        {
            "any": [
                {"threshold": {"metric": M, "threshold": 0.9, "window": 2}},
                {"frame_budget": {"frames": "5e6"}},
            ]
        }
    )
    assert isinstance(c, AnyOf) and c.criteria[1].frames == 5_000_000
    with pytest.raises(ValueError, match="unknown criterion kind 'treshold'"):
        criterion_from_config({"treshold": {}})
    with pytest.raises(ValueError, match="bad arguments for criterion 'threshold'"):
        criterion_from_config({"threshold": {"metric": M}})
    with pytest.raises(ValueError, match="exactly one key"):
        criterion_from_config({"threshold": {}, "plateau": {}})
