"""Hydra configs: every task × curriculum composes and shows its stages; bad input fails early."""

from __future__ import annotations

import pytest

from curriculum_rl import list_tasks, load_task
from curriculum_rl.cli import show
from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.overrides import check_override_keys
from curriculum_rl.run_objects import build_curriculum, required_params, resolve_env_config
from tests.helpers import compose, require_pointmass


def _pairs():
    pairs = []
    for name in list_tasks():
        try:
            plugin = load_task(name)
            # A curriculum with required parameters (the gymnasium tasks' `schedule`: which
            # knobs, which values) has no stages without them; its own tests build it.
            pairs += [
                (name, c)
                for c in plugin.curriculum_names
                if c == "default" or not required_params(plugin.curricula[c])
            ]
        except Exception:  # reported by the test itself instead of breaking collection
            pairs.append((name, "default"))
    return pairs


@pytest.mark.parametrize(("task", "curriculum"), _pairs())
def test_every_task_and_curriculum_composes_and_prints_its_stage_table(task, curriculum, capsys):
    cfg = compose([f"task={task}", f"curriculum={curriculum}"])
    assert cfg.task.name == task
    table = show(cfg)
    plugin = load_task(task)
    stages = build_curriculum(plugin, cfg.curriculum).stages
    assert all(stage.name in table for stage in stages)
    assert capsys.readouterr().out.strip().endswith(table.strip().splitlines()[-1].strip())


def test_defaults_follow_table_2_first_column():
    require_pointmass()
    from curriculum_rl.config.schema import AlgoConfig, CollectorConfig

    a, c = AlgoConfig(), CollectorConfig()
    assert (a.gamma, a.gae_lambda, a.clip_epsilon, a.entropy_coeff) == (0.99, 0.9, 0.3, 3.62109e-6)
    assert (a.lr, a.minibatch_size, a.epochs, a.log_std_init) == (2.55673e-5, 32, 10, -2.0)
    assert c.num_envs * a.steps_per_env == 2048
    assert (a.lstm_hidden, list(a.mlp_hidden)) == (256, [256, 256])


def test_throughput_preset_sets_its_env_count_and_row_minibatches_and_yields_to_overrides():
    cfg = compose(["task=baoding", "algo=throughput"])
    assert (cfg.collector.num_envs, cfg.algo.minibatch_size, cfg.algo.sequence_length) == (
        64,
        1024,
        128,
    )
    assert cfg.algo.lr == compose(["task=baoding"]).algo.lr  # otherwise the reference's settings
    assert (
        compose(["task=baoding", "algo=throughput", "collector.num_envs=16"]).collector.num_envs
        == 16
    )


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("algo.lrr=1", "unknown config key 'algo.lrr' \\(did you mean lr\\?\\); keys of algo: lr,"),
        ("colector.num_envs=2", "unknown config key 'colector.num_envs'.*keys of the top level"),
        ("eval.episode=3", "did you mean episodes"),
    ],
)
def test_unknown_override_keys_fail_naming_the_valid_keys(override, message):
    with pytest.raises(ConfigError, match=message):
        check_override_keys([override])


def test_task_specific_subtrees_and_group_choices_are_left_to_later_checks():
    check_override_keys(
        [
            "task=x",
            "curriculum=y",
            "task.env.anything=1",
            "curriculum.params.threshold=0.5",
            "hydra.run.dir=/tmp/x",
            "seed=3",
        ]
    )


def test_plugin_level_values_are_checked_with_their_choices():
    require_pointmass()
    plugin = load_task("pointmass")
    with pytest.raises(ConfigError, match="task.env keys: \\['episode_steps'"):
        resolve_env_config(plugin, {"episode_step": 3})
    with pytest.raises(ConfigError, match="no curriculum 'sds'; curriculum choices: default, "):
        build_curriculum(plugin, {"name": "sds"})
    with pytest.raises(ConfigError, match="no parameter\\(s\\) \\['treshold'\\].*accepts"):
        build_curriculum(plugin, {"name": "distance", "params": {"treshold": 0.2}})
    cur = build_curriculum(plugin, {"name": "distance", "params": {"distances": [0.1, 2.0]}})
    assert [s.params.target_distance for s in cur.stages] == [0.1, 2.0]


def test_explicit_stage_lists_replace_the_generator():
    require_pointmass()
    cfg = compose(
        [
            "task=pointmass",
            "+curriculum.stages=[{name: near, params: {target_distance: 0.1}},"
            "{name: far, params: {target_distance: 3.0}, promote: {threshold: 0.3}}]",
        ]
    )
    cur = build_curriculum(load_task("pointmass"), cfg.curriculum)
    assert [s.name for s in cur.stages] == ["near", "far"]
    assert "0.3" in cur.stages[1].criterion.describe()


def test_handoff_init_from_and_start_stage_defaults_and_keys():
    require_pointmass()
    cfg = compose(["task=pointmass"])
    assert (cfg.curriculum.handoff, cfg.curriculum.start_stage, cfg.init_from) == (
        "best",
        None,
        None,
    )
    check_override_keys(
        ["curriculum.handoff=current", "curriculum.start_stage=2", "init_from=/some/run"]
    )
    assert compose(["task=pointmass", "curriculum.start_stage=2"]).curriculum.start_stage == "2"
    with pytest.raises(ConfigError, match="did you mean init_from"):
        check_override_keys(["init_frm=/some/run"])
