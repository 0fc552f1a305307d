"""Curriculum cursor, timeline, algorithm overrides, state round trips; stage transitions."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from curriculum_rl import (
    Curriculum,
    FrameBudget,
    MetricThreshold,
    Outcome,
    PromotionDefaults,
    Stage,
    StageRecord,
    StageTransition,
    format_stage_table,
    sds_shape,
    single_stage,
    stages_from_entries,
)

M = "eval/solved_fraction"


@dataclass(frozen=True)
class Params:
    distance: float = 1.0
    speed: float = 0.0
    random_phase: bool = True
    noise: float = 0.0
    ranges: tuple = (1.0, 1.0)


def three_stages() -> list[Stage]:
    return [
        Stage("a", Params(0.1), MetricThreshold(M, 0.5, window=2)),
        Stage("b", Params(0.5), MetricThreshold(M, 0.5), algo={"lr": 1e-4}),
        Stage("c", Params(1.0), MetricThreshold(M, 0.7), algo={"clip_epsilon": 0.2}),
    ]


def test_observe_promotes_records_the_timeline_and_resets_the_next_criterion():
    cur = Curriculum(three_stages())
    assert cur.observe({M: 0.9}, 100, 100).outcome is Outcome.STAYED  # window of 2 not full
    d = cur.observe({M: 0.9}, 200, 200)
    assert (
        d.outcome is Outcome.PROMOTED
        and (d.from_stage, d.to_stage) == (0, 1)
        and cur.stage.name == "b"
    )
    first = cur.timeline[0]
    assert (first.start_frame, first.end_frame, first.metric) == (0, 200, M)
    assert first.value == pytest.approx(0.9)
    assert cur.timeline[1].start_frame == 200 and cur.timeline[1].end_frame is None


def test_after_last_stop_finishes_and_continue_keeps_training():
    for after_last, outcome in (("stop", Outcome.FINISHED), ("continue", Outcome.MASTERED)):
        cur = Curriculum(three_stages()[2:], after_last=after_last)
        d = cur.observe({M: 0.8}, 10, 10)
        assert d.outcome is outcome and cur.mastered_last
        assert (d.from_stage, d.to_stage) == (0, 0)
        # later evaluations change nothing
        assert cur.observe({M: 0.8}, 20, 20).outcome is Outcome.STAYED


def test_algo_overrides_accumulate_over_stages():
    cur = Curriculum(three_stages())
    base = {"lr": 3e-5, "clip_epsilon": 0.3, "epochs": 10}
    assert cur.algo_settings(base) == base
    cur.index = 2
    assert cur.algo_settings(base) == {"lr": 1e-4, "clip_epsilon": 0.2, "epochs": 10}


def test_state_dict_round_trip_and_mismatched_stages():
    cur = Curriculum(three_stages())
    cur.observe({M: 0.9}, 1, 1)
    cur.observe({M: 0.9}, 2, 2)
    cur.observe({M: 0.1}, 3, 3)
    restored = Curriculum(three_stages())
    restored.load_state_dict(cur.state_dict())
    assert restored.index == 1 and restored.timeline == cur.timeline
    assert restored.stage.criterion.state_dict() == cur.stage.criterion.state_dict()
    with pytest.raises(ValueError, match="different stages"):
        Curriculum(three_stages()[:2]).load_state_dict(cur.state_dict())


def test_bad_curricula_fail_clearly():
    with pytest.raises(ValueError, match="at least one stage"):
        Curriculum([])
    with pytest.raises(ValueError, match="repeated: \\['a'\\]"):
        Curriculum([Stage("a", Params(), FrameBudget(1)), Stage("a", Params(), FrameBudget(1))])
    with pytest.raises(ValueError, match="unknown algorithm override"):
        Stage("a", Params(), FrameBudget(1), algo={"learning_rate": 1})


def test_state_dicts_saved_before_handoff_fields_existed_still_load():
    cur = Curriculum(three_stages())
    cur.observe({M: 0.9}, 1, 1)
    cur.observe({M: 0.9}, 2, 2)
    old = cur.state_dict()
    for record in old["timeline"]:
        for key in ("handoff", "handoff_frame", "handoff_value"):
            del record[key]
    restored = Curriculum(three_stages())
    restored.load_state_dict(old)
    assert [r.start_frame for r in restored.timeline] == [0, 2]
    assert restored.timeline[1].handoff is None and restored.timeline[1].handoff_frame is None


def test_stage_index_by_name_or_index_and_starting_mid_curriculum():
    cur = Curriculum(three_stages())
    assert [cur.stage_index(r) for r in ("b", 2, "2", "0")] == [1, 2, 2, 0]
    for bad in ("d", 3, "-1"):
        with pytest.raises(ValueError, match="no stage .*stages: a, b, c"):
            cur.stage_index(bad)
    cur.start_at(1)
    assert cur.stage.name == "b" and cur.timeline == [StageRecord(1, "b", 0)]
    base = {"lr": 3e-5, "clip_epsilon": 0.3}
    assert cur.algo_settings(base) == {"lr": 1e-4, "clip_epsilon": 0.3}  # earlier overrides count
    d = cur.observe({M: 0.9}, 10, 10)
    assert (
        d.outcome is Outcome.PROMOTED
        and cur.timeline[0].end_frame == 10
        and cur.timeline[1].index == 2
    )


def test_transition_plan_sends_params_applies_overrides_and_checkpoints():
    stages = three_stages()
    stages[2].transition = {"reset_optimizer": True}
    cur = Curriculum(stages)
    transition = StageTransition(reset_normalizer=False)
    base = {"lr": 3e-5, "clip_epsilon": 0.3}
    cur.index = 1
    plan = transition.plan(cur, base, 1000, "promoted")
    assert plan.handoff == "best"  # the default
    assert (plan.stage, plan.name, plan.params) == (1, "b", Params(0.5))  # version = stage
    assert plan.algo == {"lr": 1e-4, "clip_epsilon": 0.3}
    assert plan.reset_optimizer is False and plan.reset_normalizer is False
    assert plan.checkpoint is True and plan.checkpoint_reason == "stage 1 (b) start"
    assert plan.event == {
        "stage": 1,
        "name": "b",
        "frames": 1000,
        "reason": "promoted",
        "algo": {"lr": 1e-4},
        "reset_optimizer": False,
        "reset_normalizer": False,
    }
    assert base == {"lr": 3e-5, "clip_epsilon": 0.3}  # the base is not modified
    cur.index = 2
    plan = transition.plan(cur, base, 2000, "promoted")
    # the stage's transition dict overrides the run's options for that stage
    assert plan.reset_optimizer is True and plan.reset_normalizer is False
    assert plan.algo == {"lr": 1e-4, "clip_epsilon": 0.2}
    assert plan.event["stage"] == 2 and plan.event["reset_optimizer"] is True
    assert plan.event["reset_normalizer"] is False and plan.event["algo"] == {"clip_epsilon": 0.2}
    assert plan.checkpoint is True


def test_transition_plan_names_the_handoff_only_at_a_boundary():
    cur = Curriculum(three_stages())
    cur.observe({M: 0.9}, 1, 1)
    cur.observe({M: 0.9}, 2000, 2000)
    base = {"lr": 3e-5, "clip_epsilon": 0.3}
    assert StageTransition().plan(cur, base, 2000, "p").handoff == "best"
    assert StageTransition(handoff="current").plan(cur, base, 2000, "p").handoff == "current"
    # planning does not record the hand-off: the trainer does once it is done
    assert cur.timeline[1].handoff is None
    # a run's start or resume sets the stage up without handing anything over
    for options in (
        StageTransition(reset_optimizer=True, reset_normalizer=True),
        StageTransition(),
    ):
        plan = options.plan(cur, base, 0, "run start", False)
        assert plan.handoff is None and "handoff" not in plan.event
        assert (plan.reset_optimizer, plan.reset_normalizer, plan.checkpoint) == (False,) * 3
        assert plan.event["reset_optimizer"] is False and plan.event["reset_normalizer"] is False
        assert (plan.stage, plan.params, plan.algo) == (
            1,
            Params(0.5),
            {"lr": 1e-4, "clip_epsilon": 0.3},
        )
        assert plan.event["reason"] == "run start" and plan.event["frames"] == 0
    with pytest.raises(ValueError, match="handoff='last'; choices: best, current"):
        StageTransition(handoff="last")


def test_stages_from_entries_accumulate_params_and_take_criteria():
    defaults = PromotionDefaults(M, 0.9, window=3, max_frames=1_000)
    stages = stages_from_entries(
        [
            {"name": "s0", "params": {"distance": 0.2}},
            {"name": "s1", "params": {"speed": 2}, "algo": {"lr": 1e-4}},
            {"name": "s2", "params": {"ranges": [0.5, 2.0]}, "promote": {"threshold": 0.5}},
            {"name": "s3", "promote": {"frame_budget": {"frames": 10}}},
        ],
        Params(),
        defaults,
    )
    assert stages[1].params == Params(distance=0.2, speed=2.0)
    assert stages[2].params.ranges == (0.5, 2.0) and stages[2].params.distance == 0.2
    assert "0.5" in stages[2].criterion.describe() and "1k frames" in stages[2].criterion.describe()
    assert isinstance(stages[3].criterion, FrameBudget)
    with pytest.raises(ValueError, match="unknown Params field"):
        stages_from_entries([{"name": "x", "params": {"distanse": 1}}], Params(), defaults)
    with pytest.raises(ValueError, match="unknown key"):
        stages_from_entries([{"name": "x", "parms": {}}], Params(), defaults)


class Knobs:
    def hold(self, p):
        return Params(p.distance, 0.0, p.random_phase, p.noise)

    def speed(self, p, v):
        return Params(p.distance, float(v), p.random_phase, p.noise)

    def random_phase(self, p, on):
        return Params(p.distance, p.speed, on, p.noise)

    def randomise_targets(self, p, level):
        return Params(float(level), p.speed, p.random_phase, p.noise)

    def randomise_physics(self, p, level):
        return Params(p.distance, p.speed, p.random_phase, float(level))

    def final(self, p):
        return Params(1.0, 5.0, False, 1.0)


def test_sds_shape_orders_static_then_dynamic_then_randomisation():
    stages = sds_shape(
        Knobs(),
        Params(),
        PromotionDefaults(M, 0.9),
        random_phase_speeds=[1, 2],
        fixed_start_speeds=[3],
        target_levels=[0.5],
        physics_levels=[0.5],
    )
    names = [s.name for s in stages]
    assert names == [
        "01_hold",
        "02_speed_1_rp",
        "03_speed_2_rp",
        "04_speed_3",
        "05_targets_0.5",
        "06_physics_0.5",
        "07_final",
    ]
    assert stages[0].params.speed == 0 and stages[0].params.random_phase
    assert stages[3].params == Params(1.0, 3.0, False, 0.0)
    assert stages[-1].params == Params(1.0, 5.0, False, 1.0)
    table = format_stage_table(stages)
    assert "04_speed_3" in table and "random_phase=False" in table


def test_sds_shape_adjustments_carry_forward_and_after_final_stages_accumulate():
    stages = sds_shape(
        Knobs(),
        Params(),
        PromotionDefaults(M, 0.9),
        random_phase_speeds=[1],
        fixed_start_speeds=[2, 3],
        adjust={
            2: {"params": {"noise": 0.5}, "algo": {"lr": 1e-3}},
            "04_speed_3": {"promote": {"threshold": 0.4}},
        },
        after_final=[{"name": "longer", "params": {"distance": 2.0}}],
    )
    assert [s.params.noise for s in stages[:4]] == [0.0, 0.5, 0.5, 0.5]
    assert stages[1].algo == {"lr": 1e-3} and "0.4" in stages[3].criterion.describe()
    assert stages[-1].name == "06_longer" and stages[-1].params.distance == 2.0
    with pytest.raises(ValueError, match="adjust names stages that do not exist"):
        sds_shape(
            Knobs(),
            Params(),
            PromotionDefaults(),
            random_phase_speeds=[],
            fixed_start_speeds=[1],
            adjust={9: {}},
        )


def test_single_stage_is_the_none_ablation():
    (stage,) = single_stage("final", Params(2.0))
    assert stage.params.distance == 2.0 and not stage.criterion.update({M: 1.0}, 10**9).promote
