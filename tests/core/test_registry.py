"""Task discovery through entry points: listing imports nothing, broken plugins fail loudly."""

from __future__ import annotations

import subprocess
import sys

import pytest

from curriculum_rl import MetricSpec, TaskPlugin, load_task
from curriculum_rl.registry import BrokenPluginError, TaskNotFoundError
from tests.helpers import add_test_plugin, compose, require_pointmass


def test_listing_reads_names_without_importing_any_plugin():
    code = (
        "import sys; from curriculum_rl import list_tasks; names = list_tasks(); "
        "loaded = [m for m in sys.modules if m.startswith(('curriculum_rl_tasks.', "
        "'curriculum_rl_pointmass'))]; print(names, loaded)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    names, loaded = out.stdout.strip().split("] ", 1)
    assert "baoding" in names
    assert loaded == "[]", f"listing imported plugin modules: {loaded}"


def test_load_task_returns_the_plugin_and_unknown_names_list_the_installed_ones():
    require_pointmass()
    plugin = load_task("pointmass")
    assert isinstance(plugin, TaskPlugin) and plugin.name == "pointmass"
    with pytest.raises(
        TaskNotFoundError, match="unknown task 'nope'; installed tasks: .*pointmass"
    ):
        load_task("nope")


def test_a_broken_plugin_fails_naming_its_entry_point(monkeypatch):
    add_test_plugin(monkeypatch, "broken", "no_such_module_anywhere:PLUGIN")
    with pytest.raises(BrokenPluginError, match="'no_such_module_anywhere:PLUGIN'.*ModuleNotFound"):
        load_task("broken")
    add_test_plugin(monkeypatch, "notaplugin", "json:dumps")
    with pytest.raises(BrokenPluginError, match="not a curriculum_rl.TaskPlugin"):
        load_task("notaplugin")


def test_plugin_definitions_are_validated():
    from dataclasses import dataclass

    @dataclass
    class P:
        x: int = 0

    kwargs = dict(
        name="t",
        description="",
        params_type=P,
        env_config_type=P,
        env_type=None,
        metrics=(),
        primary_metric="m",
        curricula={"c": list},
        default_curriculum="c",
    )
    with pytest.raises(ValueError, match="primary_metric 'm' is not one of its metrics"):
        TaskPlugin(**kwargs)
    kwargs["metrics"] = (MetricSpec("m", ""),)
    with pytest.raises(ValueError, match="run_config sets task.name; it is the plugin's name"):
        TaskPlugin(**kwargs, run_config={"task": {"name": "other"}})
    with pytest.raises(TypeError, match="run_config must be a mapping of plain data"):
        TaskPlugin(**kwargs, run_config={"algo": {"lr": object()}})
    made = []
    plugin = TaskPlugin(
        **{**kwargs, "env_type": lambda *args: made.append(args) or "env"},
        run_config={"total_frames": 5},
    )
    assert plugin.make_env(2, "params", "config", 7) == "env" and made == [
        (2, "params", "config", 7)
    ]


def test_a_broken_plugin_chosen_on_the_command_line_fails_in_one_line(monkeypatch, capsys):
    from curriculum_rl.cli import main

    add_test_plugin(monkeypatch, "broken", "no_such_module_anywhere:PLUGIN")
    for mode in ("show", "train"):
        with pytest.raises(SystemExit) as stop:
            main(["task=broken", f"mode={mode}"])
        assert stop.value.code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err, err
        assert "task plugin 'broken'" in err and "'no_such_module_anywhere:PLUGIN'" in err
    require_pointmass()  # the other tasks still compose
    from curriculum_rl.cli import show

    assert "distance_1" in show(compose(["task=pointmass"]))
