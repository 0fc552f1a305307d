"""Hydra configs: every task × curriculum composes and shows its stages; bad input fails early."""

from __future__ import annotations

from types import MappingProxyType

import pytest
from omegaconf import OmegaConf

from curriculum_rl import list_tasks, load_task
from curriculum_rl.cli import show
from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.overrides import check_override_keys
from curriculum_rl.run_objects import build_curriculum, required_params, resolve_env_config
from tests.helpers import add_test_plugin, compose, require_pointmass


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


def test_fast_preset_keeps_table_2_s_batch_and_sequences_with_many_sequence_minibatches():
    table2 = compose(["task=baoding"])
    cfg = compose(["task=baoding", "algo=fast"])
    batch = cfg.collector.num_envs * cfg.algo.steps_per_env
    assert batch == table2.collector.num_envs * table2.algo.steps_per_env == 2048
    assert (cfg.collector.num_envs, cfg.collector.rollout_length) == (64, 32)
    assert (cfg.algo.minibatch_size, cfg.algo.sequence_length, cfg.algo.lr) == (512, 32, 2.0e-4)
    assert cfg.algo.sequence_length == table2.algo.sequence_length
    # Standardised per sequence, as Table 2's one-sequence minibatches are.
    assert (cfg.algo.advantage_norm, table2.algo.advantage_norm) == ("sequence", "minibatch")
    assert (cfg.algo.epochs, table2.algo.epochs) == (5, 10)
    for key in ("clip_epsilon", "gamma", "gae_lambda", "entropy_coeff", "critic_coeff"):
        assert cfg.algo[key] == table2.algo[key], key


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
            "curriculum.params_for.sds.threshold=0.5",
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


def test_params_for_gives_each_curriculum_of_a_sweep_its_own_parameters():
    """One sweep over curricula (``curriculum=none,distance``) where only ``distance`` takes
    promotion parameters: ``curriculum.params_for.distance.*`` apply when it runs, are checked
    when another does, and a typo in either the curriculum or the parameter is refused."""
    require_pointmass()
    plugin = load_task("pointmass")
    sweep = ["curriculum.params_for.distance.distances=[0.1,2.0]"]
    for choice, stage_count in (("none", 1), ("distance", 2)):
        cfg = compose(["task=pointmass", f"curriculum={choice}", *sweep])
        cur = build_curriculum(plugin, cfg.curriculum)
        assert len(cur.stages) == stage_count, choice
    cfg = compose(["task=pointmass", "curriculum=distance", *sweep])
    assert [s.params.target_distance for s in build_curriculum(plugin, cfg.curriculum).stages] == [
        0.1,
        2.0,
    ]
    with pytest.raises(ConfigError, match="params_for.distanse: task 'pointmass' has no curr"):
        build_curriculum(plugin, {"name": "none", "params_for": {"distanse": {}}})
    with pytest.raises(ConfigError, match="no parameter\\(s\\) \\['treshold'\\].*params_for"):
        build_curriculum(plugin, {"name": "none", "params_for": {"distance": {"treshold": 1}}})
    with pytest.raises(ConfigError, match="give one or the other"):
        build_curriculum(
            plugin,
            {"stages": [{"name": "a"}], "params_for": {"distance": {"threshold": 0.1}}},
        )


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


def test_a_task_config_is_its_plugins_run_config_under_its_name():
    require_pointmass()
    plugin = load_task("pointmass")
    cfg = compose(["task=pointmass"])
    assert cfg.task.name == "pointmass" and dict(cfg.task.env) == {}
    assert (cfg.algo.lr, cfg.collector.num_envs, cfg.total_frames) == (1e-3, 32, 1_000_000)
    assert cfg.algo.lr == plugin.run_config["algo"]["lr"]
    assert cfg.eval.final_task is False  # what the run config leaves out: the core's default
    baoding = compose(["task=baoding"])
    assert dict(baoding.task.env) == {
        "observation": "joints",
        "action_mapping": "sigmoid",
        "physics_threads": 2,
    }


def test_curriculum_params_are_the_generators_defaults_and_default_leaves_them_empty():
    require_pointmass()
    cfg = compose(["task=pointmass", "curriculum=distance"])
    assert OmegaConf.to_container(cfg.curriculum.params) == {
        "distances": [0.25, 0.5, 1.0],
        "threshold": 0.6,
        "final_threshold": 0.55,
        "window": 2,
        "min_frames": 0,
        "max_frames": None,
        "distance_weight": 1.0,
    }
    params = compose(["task=pointmass", "curriculum=distance", "curriculum.params.window=5"])
    assert params.curriculum.params.window == 5 and params.curriculum.params.threshold == 0.6
    default = compose(["task=pointmass"])
    assert default.curriculum.name == "default" and dict(default.curriculum.params) == {}
    # so that another curriculum chosen by name on top of it gets its own defaults
    budget = compose(["task=pointmass", "curriculum.name=budget"]).curriculum
    assert len(build_curriculum(load_task("pointmass"), budget).stages) == 3


def test_generator_defaults_hold_plain_data_only():
    from curriculum_rl.run_objects import generator_defaults

    table = MappingProxyType({"a": (3,)})  # plain data in an immutable mapping
    thing = object()

    def generator(base_params, needed, ranges=(1, 2), table=table, obj=thing, x=None):
        return []

    assert generator_defaults(generator) == {"ranges": [1, 2], "table": {"a": [3]}, "x": None}


def test_two_tasks_with_a_curriculum_of_one_name_each_compose_their_own_defaults(monkeypatch):
    require_pointmass()
    add_test_plugin(monkeypatch, "twin_near", "twin_tasks:NEAR")
    add_test_plugin(monkeypatch, "twin_far", "twin_tasks:FAR")
    for task, distance, label, frames in (
        ("twin_near", 0.3, "near", 1000),
        ("twin_far", 0.9, "far", 2000),
    ):
        cfg = compose([f"task={task}", "curriculum=reach"])
        assert cfg.task.name == task and cfg.curriculum.name == "reach"
        assert dict(cfg.curriculum.params) == {"distance": distance, "label": label}
        assert cfg.total_frames == frames and cfg.task.env.episode_steps == 20
        (stage,) = build_curriculum(load_task(task), cfg.curriculum).stages
        assert stage.params.target_distance == distance
    cfg = compose(["task=twin_far", "curriculum=reach", "curriculum.params.distance=0.5"])
    assert cfg.curriculum.params == {"distance": 0.5, "label": "far"}
    assert compose(["task=twin_near", "curriculum=none"]).curriculum.params == {}


def test_the_store_holds_the_installed_tasks_only(monkeypatch):
    require_pointmass()
    from hydra.core.config_store import ConfigStore

    with monkeypatch.context() as patch:
        add_test_plugin(patch, "twin_near", "twin_tasks:NEAR")
        compose(["task=pointmass"])
        assert "twin_near.yaml" in ConfigStore.instance().repo["task"]
    compose(["task=pointmass"])
    tasks = ConfigStore.instance().repo["task"]
    assert "twin_near.yaml" not in tasks and "twin_near_reach.yaml" not in tasks
    assert {f"{name}.yaml" for name in list_tasks()} == set(tasks)
