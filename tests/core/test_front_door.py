"""The front door: every bad value is one line before any work, help pages, no stray folders."""

from __future__ import annotations

import os
import subprocess

import pytest

from curriculum_rl.cli import main
from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.validate import Range, check_device
from tests.core.test_cli import run_cli
from tests.helpers import CLI, TINY, require_pointmass


def _fails(capsys, *args: str) -> str:
    with pytest.raises(SystemExit) as stop:
        main(list(args))
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("total_frames=-5", "total_frames=-5 is out of range: must be an integer >= 1"),
        ("algo.epochs=0", "algo.epochs=0 is out of range: must be an integer >= 1"),
        ("eval.episodes=-1", "eval.episodes=-1 is out of range: must be an integer >= 1"),
        ("algo.gamma=1.5", "algo.gamma=1.5 is out of range: must be a number in (0, 1]"),
        ("algo.gae_lambda=0", "algo.gae_lambda=0.0 is out of range: must be a number in (0, 1]"),
        ("algo.lr=0", "algo.lr=0.0 is out of range: must be a number > 0"),
        ("algo.mlp_hidden=[256,0]", "every width must be an integer >= 1"),
        ("collector.workers=3", "does not split evenly over collector.workers=3"),
        ("logger.backend=tb", "logger.backend='tb'; choices: csv, tensorboard, wandb, mlflow"),
        ("mode=shw", "mode='shw'; choices: train, show, eval"),
        ("curriculum.after_last=halt", "curriculum.after_last='halt'; choices: continue, stop"),
        ("curriculum.handoff=last", "curriculum.handoff='last'; choices: best, current"),
        ("device=foo", "device='foo'; choices: cpu, cuda, cuda:N"),
        ("algo.epochs=ten", "algo.epochs=ten: Value 'ten' of type 'str' could not be converted"),
        ("algo=fastest", "choices for algo: default, fast, table2_late, throughput"),
    ],
)
def test_bad_values_fail_in_one_line_before_any_work(tmp_path, capsys, override, message):
    require_pointmass()
    err = _fails(capsys, "task=pointmass", override, f"run_dir={tmp_path / 'run'}")
    assert message in err
    assert not (tmp_path / "run").exists() and not (tmp_path / "runs").exists()


def test_a_bad_sweep_job_is_named(capsys):
    require_pointmass()
    err = _fails(capsys, "-m", "task=pointmass", "curriculum=none,budget", "algo.epochs=1,0")
    assert "algo.epochs=0 is out of range" in err and "in the sweep job" in err


def test_an_unknown_curriculum_lists_the_tasks_own(capsys):
    require_pointmass()
    err = _fails(capsys, "task=pointmass", "curriculum=sds", "mode=show")
    assert "task 'pointmass' has no curriculum 'sds'; curriculum choices: default, budget" in err


def test_an_absent_cuda_device_is_one_clear_error():
    check_device("cpu", lambda: 0)
    check_device("cuda:1", lambda: 2)
    with pytest.raises(ConfigError, match="no CUDA device is available; use device=cpu"):
        check_device("cuda", lambda: 0)
    with pytest.raises(ConfigError, match="'cuda:2', but 2 CUDA device"):
        check_device("cuda:2", lambda: 2)


def test_ranges_describe_themselves():
    assert Range(0, 1, low_open=True).describe() == "a number in (0, 1]"
    assert Range(1, integer=True).holds(3) and not Range(1, integer=True).holds(2.5)


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_says_what_the_tool_does(capsys, flag):
    require_pointmass()
    main([flag])
    out = capsys.readouterr().out
    for part in ("usage: curriculum-rl", "modes (mode=...)", "config groups:", "examples:"):
        assert part in out
    assert "pointmass   distance, budget, none" in out
    assert "algo        default, fast, table2_late, throughput" in out


@pytest.mark.parametrize("args", [["--help"], ["--list-tasks"]])
def test_a_reader_that_leaves_early_gets_no_traceback(args):
    """``curriculum-rl --help | head``: stdout's reader is gone before the text is written."""
    read, write = os.pipe()
    os.close(read)
    try:
        proc = subprocess.run([*CLI, *args], stdout=write, stderr=subprocess.PIPE, timeout=120)
    finally:
        os.close(write)
    assert proc.returncode == 141 and proc.stderr.decode() == ""


def test_task_help_lists_its_curricula_and_knobs(capsys):
    require_pointmass()
    main(["task=pointmass", "--help"])
    out = capsys.readouterr().out
    assert "curricula (curriculum=<name>):" in out and "distance (default)" in out
    assert "curriculum.params:" in out and "env options (task.env.<key>=" in out
    assert "stage params (" in out


def test_no_folder_is_created_but_the_runs_own(tmp_path):
    """mode=show and mode=eval create nothing; a run with run_dir= or resume= only its own."""
    require_pointmass()
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    run_cli("task=pointmass", "mode=show", cwd=cwd)
    assert list(cwd.iterdir()) == []
    run = tmp_path / "run"
    run_cli("task=pointmass", "total_frames=800", f"run_dir={run}", *TINY, cwd=cwd)
    assert list(cwd.iterdir()) == [] and (run / "checkpoints").is_dir()
    run_cli("task=pointmass", "total_frames=1600", f"resume={run}", *TINY, cwd=cwd)
    out = tmp_path / "eval"
    run_cli("task=pointmass", "mode=eval", f"evaluate.checkpoint={run}", "evaluate.episodes=2",
            "evaluate.num_envs=2", f"evaluate.out_dir={out}", cwd=cwd)  # fmt: skip
    assert list(cwd.iterdir()) == [] and (out / "summary.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cwd", "eval", "run"]


@pytest.mark.parametrize(("task", "fps"), [("baoding", 40), ("pen", 100)])
def test_videos_play_at_the_envs_control_rate(task, fps):
    from curriculum_rl import load_task
    from curriculum_rl.run_objects import resolve_env_config
    from curriculum_rl.video import video_fps

    plugin = load_task(task)
    env = plugin.make_env(1, plugin.params_type(), resolve_env_config(plugin, {}), 0)
    try:
        assert video_fps(env) == fps
    finally:
        env.close()
