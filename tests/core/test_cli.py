"""The command line: listing, showing, smoke training, clear errors, kill and resume, packaging."""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from curriculum_rl.train.run_dir import read_timeline
from tests.helpers import CLI, TINY, require_pointmass, run_cli

REPO = Path(__file__).resolve().parents[2]


def test_list_tasks_prints_tasks_with_their_curricula():
    require_pointmass()
    out = run_cli("--list-tasks").stdout
    assert "pointmass:" in out and "curricula: default, budget, distance, none" in out


def test_show_prints_the_stage_table():
    require_pointmass()
    out = run_cli("task=pointmass", "curriculum=distance", "mode=show").stdout
    assert "3 stages" in out and "distance_0.5" in out and "target_distance=0.5" in out


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["task=pointmass", "algo.lrr=1"], 2, "unknown config key 'algo.lrr' (did you mean lr?)"),
        (["task=nosuchtask"], 2, "choices for task: baoding, "),
        (["task=pointmass", "curriculum=nosuch"], 2, "curriculum choices: default, budget"),
        (["task=pointmass", "task.env.episode_step=3", "mode=show"], 2, "task.env keys"),
        (["task=pointmass", "resume=/no/such/run"], 2, "checkpoint /no/such/run does not exist"),
    ],
)
def test_bad_input_fails_before_any_work_with_a_clear_message(tmp_path, args, code, message):
    require_pointmass()
    out = run_cli(*args, f"run_dir={tmp_path / 'run'}", check=False)
    assert out.returncode == code, out.stderr
    assert message in out.stderr
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "run" / "metrics.csv").exists()


def test_smoke_training_run_writes_a_complete_run_directory(tmp_path):
    require_pointmass()
    out = run_cli("task=pointmass", *TINY, "total_frames=1600", f"run_dir={tmp_path / 'run'}")
    assert "1600 frames" in out.stdout
    names = {p.name for p in (tmp_path / "run").iterdir()}
    assert {"config.yaml", "metrics.csv", "timeline.csv", "events.jsonl", "checkpoints"} <= names


def test_multirun_runs_every_combination(tmp_path):
    require_pointmass()
    run_cli(
        "-m",
        "task=pointmass",
        "curriculum=distance,none",
        *TINY,
        "total_frames=800",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
    )
    runs = sorted(p.name for p in (tmp_path / "sweep").iterdir() if p.is_dir())
    assert len(runs) == 2 and "curriculum=none" in runs[1]
    for run in runs:
        assert (tmp_path / "sweep" / run / "timeline.csv").exists()


def test_a_run_killed_after_a_checkpoint_resumes_to_the_same_stage_and_frames(tmp_path):
    """Frame-budget promotion makes both runs' stage sequence deterministic in frames."""
    require_pointmass()
    common = [
        "task=pointmass",
        "curriculum=budget",
        *TINY,
        "task.env.episode_steps=50",
        "curriculum.params.frames_per_stage=1600",
        "total_frames=5600",
        "checkpoint.every_frames=800",
    ]
    straight = tmp_path / "straight"
    run_cli(*common, f"run_dir={straight}")
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        [*CLI, *common, f"run_dir={killed}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.time() + 300
    target = killed / "checkpoints" / "ckpt_000000002400.pt"
    while not target.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert target.exists(), "the run ended before writing its checkpoint at 2400 frames"
    assert not (killed / "checkpoints" / "ckpt_000000005600.pt").exists()
    run_cli(*common, f"run_dir={killed}", f"resume={killed}")
    a, b = read_timeline(straight / "timeline.csv"), read_timeline(killed / "timeline.csv")
    assert [(r["name"], r["start_frame"]) for r in a] == [(r["name"], r["start_frame"]) for r in b]
    from curriculum_rl.train.checkpoint import load_checkpoint

    counters_a = load_checkpoint(straight)[1].counters
    counters_b = load_checkpoint(killed)[1].counters
    for key in ("frames", "frames_in_stage"):
        assert getattr(counters_a, key) == getattr(counters_b, key), key


def test_the_console_script_works_after_a_non_editable_install_from_any_directory(tmp_path):
    """Build a wheel, install it (no deps) into a fresh target and run it from elsewhere."""
    require_pointmass()
    # Built from a copy without build outputs: setuptools reuses a checkout's build/lib, which
    # keeps modules deleted since, and would leave build/ in the checkout.
    source = tmp_path / "source"
    shutil.copytree(
        REPO, source, ignore=shutil.ignore_patterns(".venv", "build", "*.egg-info", ".git", "runs")
    )
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(source)],
        check=True,
        capture_output=True,
    )
    target = tmp_path / "site"
    (wheel,) = wheels.glob("curriculum_rl-*.whl")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = subprocess.run(
        [sys.executable, "-c", "import curriculum_rl.conf as c; print(c.__file__)"],
        capture_output=True,
        text=True,
        env=env,
        cwd=elsewhere,
        check=True,
    )
    assert where.stdout.startswith(str(target)), where.stdout
    script = target / "bin" / "curriculum-rl"
    assert script.exists()
    out = run_cli(
        "task=pointmass", "mode=show", cwd=elsewhere, env=env, cmd=[sys.executable, str(script)]
    )
    assert "distance_1" in out.stdout
    out = run_cli("--list-tasks", cwd=elsewhere, env=env, cmd=[sys.executable, str(script)])
    assert "baoding" in out.stdout
    shutil.rmtree(target)


def test_parallel_multirun_with_the_joblib_launcher(tmp_path):
    require_pointmass()
    out = run_cli(
        "-m",
        "hydra/launcher=local_parallel",
        "task=pointmass",
        "curriculum=distance,none",
        *TINY,
        "total_frames=800",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
    )
    assert (
        "Joblib" in out.stdout + out.stderr
        or "joblib" in (tmp_path / "sweep" / "multirun.yaml").read_text()
    )
    runs = [p for p in (tmp_path / "sweep").iterdir() if p.is_dir()]
    assert len(runs) == 2 and all((r / "timeline.csv").exists() for r in runs)


def test_the_slurm_launcher_preset_composes():
    require_pointmass()
    out = run_cli(
        "hydra/launcher=slurm", "task=pointmass", "hydra.launcher.partition=cpu", "--cfg", "hydra"
    )
    assert "submitit_folder" in out.stdout and "partition: cpu" in out.stdout


def signal_a_running_run(command, run, sig, settle, cwd=None):
    """Start ``command`` (a training run writing ``run``), wait until it has logged and run
    ``settle`` seconds more, send ``sig``; returns ``(exit code, stderr)``."""
    proc = subprocess.Popen(
        command, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    deadline = time.time() + 300
    while time.time() < deadline and not (run / "metrics.csv").exists():
        time.sleep(0.1)
    time.sleep(settle)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def test_an_interrupted_run_keeps_a_consistent_checkpoint_and_resumes(tmp_path):
    require_pointmass()
    run = tmp_path / "run"
    command = [*CLI, "task=pointmass", *TINY, "total_frames=10000000"]
    command += ["checkpoint.every_frames=100000000", f"run_dir={run}"]
    code, err = signal_a_running_run(command, run, signal.SIGINT, settle=3)
    assert code == 130 and "interrupted" in err and "Traceback" not in err
    from curriculum_rl.train.run_dir import load_events

    (event,) = [e for e in load_events(run / "events.jsonl") if e["event"] == "interrupted"]
    assert event["signal"] == "SIGINT"
    assert event["checkpoint"].endswith(f"{event['frames']:012d}.pt")
    out = run_cli(  # no run_dir=: resuming a run directory continues in it
        "task=pointmass",
        *TINY,
        f"total_frames={event['frames'] + 800}",
        f"resume={run}",
    )
    assert f"run {run}: {event['frames'] + 800} frames" in out.stdout
    assert (run / f"config.resumed_{event['frames']}.yaml").exists()
    with open(run / "metrics.csv", newline="") as f:
        rows = [(int(r["frames"]), float(r["wall_time_s"])) for r in csv.DictReader(f)]
    before = max(w for frames, w in rows if frames <= event["frames"])
    after = min(w for frames, w in rows if frames > event["frames"])
    assert after >= before  # wall time continues across the resume


_REQUEUE_SCRIPT = """
import pathlib, signal, sys
from curriculum_rl.train.trainer import train
from tests.helpers import TINY, compose

def requeue(signum, frame):  # stands in for submitit's SIGUSR2 handler (requeue, then exit)
    pathlib.Path(sys.argv[2]).write_text("requeued")
    sys.exit(3)

signal.signal(signal.SIGUSR2, requeue)
big = ["total_frames=10000000", "checkpoint.every_frames=10000000"]
cfg = compose(["task=pointmass", *TINY, *big])
train(cfg, sys.argv[1])
"""


def test_sigusr2_checkpoints_then_hands_over_to_the_requeue_handler(tmp_path):
    """submitit signals SIGUSR2 before the time limit: the run checkpoints at the end of the
    iteration, then calls the handler installed before ours, which requeues the job."""
    require_pointmass()
    run, marker = tmp_path / "run", tmp_path / "requeued"
    command = [sys.executable, "-c", _REQUEUE_SCRIPT, str(run), str(marker)]
    code, err = signal_a_running_run(command, run, signal.SIGUSR2, settle=2, cwd=REPO)
    assert code == 3 and marker.read_text() == "requeued", err
    from curriculum_rl.train.run_dir import load_events

    (event,) = [e for e in load_events(run / "events.jsonl") if e["event"] == "interrupted"]
    assert event["signal"] == "SIGUSR2" and Path(event["checkpoint"]).is_file()
