"""Multirun job folders stay within file-name limits however many overrides a sweep has."""

from __future__ import annotations

from curriculum_rl.config.job_dirname import MAX_CHARS, job_dirname
from tests.helpers import TINY, require_pointmass, run_cli


def test_short_override_lists_name_the_folder_unchanged():
    assert job_dirname("curriculum=sds,seed=0") == "curriculum=sds,seed=0"


def test_long_override_lists_keep_task_curriculum_seed_and_a_hash_of_the_rest():
    overrides = ",".join(
        [f"++curriculum.params_for.sds.knob_{i}={i * 100000}" for i in range(8)]
        + ["curriculum=sds", "seed=2", "task=pen", "total_frames=1200000"]
    )
    name = job_dirname(overrides)
    assert name.startswith("curriculum=sds,seed=2,task=pen,overrides-"), name
    assert len(name) <= MAX_CHARS
    other = job_dirname(overrides.replace("seed=2", "seed=1"))
    assert other != name and other.split("overrides-")[1] != name.split("overrides-")[1]


def test_a_sweep_with_many_per_curriculum_params_creates_its_job_folders(tmp_path):
    """The sweep that died with 'File name too long' before its first job."""
    require_pointmass()
    sweep = tmp_path / "sweep"
    params = [
        f"curriculum.params_for.distance.{k}={v}"
        for k, v in (
            ("min_frames", 100000),
            ("max_frames", 200000),
            ("threshold", 0.5),
            ("window", 2),
        )
    ]
    run_cli(
        *("-m", "task=pointmass", "curriculum=none,distance", "seed=0,1", "mode=show"),
        *("curriculum.params.distance_weight=0", *params, f"hydra.sweep.dir={sweep}"),
        cwd=tmp_path,
    )
    jobs = sorted(p.name for p in sweep.iterdir() if p.is_dir())
    assert len(jobs) == 4, jobs
    assert all(len(j) <= MAX_CHARS + 4 and ",overrides-" in j for j in jobs), jobs
    assert {j.split("_", 1)[1].split(",overrides-")[0] for j in jobs} == {
        f"curriculum={c},seed={s},task=pointmass" for c in ("none", "distance") for s in (0, 1)
    }
    saved = (sweep / jobs[0] / ".hydra" / "overrides.yaml").read_text()
    assert "curriculum.params_for.distance.max_frames=200000" in saved


def test_a_grid_run_again_with_resume_auto_continues_in_its_job_folders(tmp_path):
    """A grid stopped part-way (a session's end, a preemption) is continued by the same
    command with ``resume=auto``: the folder names leave ``resume`` out, so each job finds
    its own checkpoints."""
    require_pointmass()
    sweep = tmp_path / "sweep"
    command = [
        *("-m", "task=pointmass", "curriculum=none", "seed=0", "total_frames=1600"),
        *(*TINY, f"hydra.sweep.dir={sweep}"),
    ]
    for extra in ([], ["resume=auto"]):
        run_cli(*command, *extra, cwd=tmp_path)
    jobs = [p for p in sweep.iterdir() if p.is_dir()]
    assert len(jobs) == 1 and "resume" not in jobs[0].name, [j.name for j in jobs]
    events = (jobs[0] / "events.jsonl").read_text()
    assert '"event": "resume"' in events, events[-1500:]
