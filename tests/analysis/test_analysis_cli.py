"""``curriculum-rl-analyze``: the one-command report end to end, each subcommand, clear errors."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

from curriculum_rl.analysis.cli import main, parse_k
from curriculum_rl.analysis.dataset import RolloutDataset, RolloutWriter
from curriculum_rl.analysis.report_sections import AnalysisError, run_synergies

PNG = b"\x89PNG\r\n\x1a\n"


def _have_umap() -> bool:
    try:
        return importlib.util.find_spec("umap") is not None
    except ValueError:  # sys.modules["umap"] is None: imports of it are blocked
        return False


HAVE_UMAP = _have_umap()


def _is_png(path) -> bool:
    return path.read_bytes()[:8] == PNG


def test_report_records_analyses_and_indexes_everything(tiny_checkpoint, tmp_path, capsys):
    out = tmp_path / "report"
    code = main(
        [
            "report",
            str(tiny_checkpoint),
            "--out",
            str(out),
            "--on",
            "near,far",
            "--episodes",
            "6",
            "--num-envs",
            "4",
            "--csi-episodes",
            "2",
            "--max-rows",
            "0",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "figures: synergies/synergies.png" in printed and "CSI (solved_fraction" in printed
    index = json.loads((out / "report.json").read_text())
    assert index["task"] == "pointmass" and index["episodes"] == 12
    ran = {"synergies", "tangling", "decoding", "direction", "csi"}
    with_umap = ran | {"umap"} if HAVE_UMAP else ran
    assert {k for k, v in index["analyses"].items() if not v["skipped"]} == with_umap
    assert "has no muscle_act" in index["analyses"]["muscles"]["skipped"]
    if not HAVE_UMAP:
        assert "umap-learn is not installed" in index["analyses"]["umap"]["skipped"]
    for name in ran:
        for suffix in (".csv", ".json", ".png"):
            assert (out / name / f"{name}{suffix}").is_file(), (name, suffix)
    for name in with_umap:
        assert _is_png(out / name / f"{name}.png")
    assert sorted(index["figures"]) == sorted(f"{n}/{n}.png" for n in with_umap)
    assert all(v["seconds"] >= 0 for v in index["analyses"].values())
    assert index["wall_time_s"] >= index["recording_s"] > 0 and "cores" in index["machine"]
    csi = index["analyses"]["csi"]["numbers"]
    assert csi["episodes_per_point"] == 4 and set(csi["orders"]) == {
        "best_to_worst",
        "worst_to_best",
    }
    assert (out / "rollouts.h5").is_file() and (out / "recording.json").is_file()
    md = (out / "report.md").read_text()
    assert "![csi](csi/csi.png)" in md and "## muscles" in md and "Skipped:" in md


def test_each_subcommand_writes_its_numbers_and_figure(tiny_checkpoint, tiny_recording, tmp_path):
    ds = str(tiny_recording)
    assert main(["synergies", ds, "--out", str(tmp_path / "s")]) == 0
    rows = (tmp_path / "s" / "synergies.csv").read_text().splitlines()
    assert rows[0].startswith("threshold,position/far") and len(rows) == 4
    assert main(["tangling", ds, "--out", str(tmp_path / "t"), "--layers", "lstm_c,action"]) == 0
    tangling = json.loads((tmp_path / "t" / "tangling.json").read_text())
    assert set(tangling) == {"lstm_c", "action"}
    assert main(["decode", ds, "--out", str(tmp_path / "d"), "--group-by-episode"]) == 0
    assert _is_png(tmp_path / "d" / "decoding.png") and _is_png(tmp_path / "d" / "direction.png")
    code = main(
        [
            "csi",
            str(tiny_checkpoint),
            "--pcs",
            ds,
            "--out",
            str(tmp_path / "c"),
            "--on",
            "far",
            "--episodes",
            "2",
            "--num-envs",
            "2",
            "--k",
            "0,2",
            "--orders",
            "best_to_worst",
        ]
    )
    assert code == 0
    csi = json.loads((tmp_path / "c" / "csi.json").read_text())
    assert [r["k_removed"] for r in csi["results"].values()] == [[0, 2]]
    rec = tmp_path / "r.h5"
    assert (
        main(["record", str(tiny_checkpoint), "--out", str(rec), "--on", "far", "--episodes", "3"])
        == 0
    )
    assert RolloutDataset(rec).n_episodes == 3 and rec.with_suffix(".json").is_file()
    assert main(["presets", "pointmass"]) == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["record", "/no/such/run", "--out", "x.h5", "--on", "far"], "/no/such/run does not exist"),
        (["synergies", "/no/such.h5", "--out", "o"], "dataset /no/such.h5 does not exist"),
        (["muscles", "{rec}", "--out", "o"], "has no muscle_act: the task's env's step_record"),
        (
            ["record", "{ckpt}", "--out", "x.h5", "--preset", "baoding_lv"],
            "preset of task 'baoding'",
        ),
        (["record", "{ckpt}", "--out", "x.h5", "--on", "nosuch"], "evaluate.on='nosuch'"),
        (["record", "{ckpt}", "--out", "x.h5"], "needs --preset NAME or --on"),
        (["report", "{ckpt}", "--out", "o", "--skip", "nope"], "unknown analyses ['nope']"),
        (["tangling", "{rec}", "--out", "o", "--layers", "nope"], "has no nope"),
    ],
)
def test_errors_are_one_clear_line(tiny_checkpoint, tiny_recording, args, message, capsys):
    args = [a.format(rec=tiny_recording, ckpt=tiny_checkpoint) for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("curriculum-rl-analyze ") and err.count("\n") == 1


def test_a_dataset_without_step_record_says_so(tmp_path):
    path = tmp_path / "bare.h5"
    with RolloutWriter(path, task="bare", attrs={"recordable": False}) as w:
        for _ in range(3):
            w.append_episode({"action": np.random.default_rng(0).standard_normal((5, 2))})
    with pytest.raises(AnalysisError, match="the task's env does not implement step_record"):
        run_synergies(RolloutDataset(path), tmp_path / "out")


def test_the_module_runs_as_a_command_and_fails_without_a_traceback(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "curriculum_rl.analysis.cli",
            "csi",
            str(tmp_path / "none"),
            "--pcs",
            str(tmp_path / "none.h5"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2, out.stderr
    assert "dataset" in out.stderr and "does not exist" in out.stderr
    assert "Traceback" not in out.stderr


def test_parse_k():
    assert parse_k(None) is None
    assert parse_k("0,3, 5") == [0, 3, 5]
    assert parse_k("0:6:2") == [0, 2, 4, 6]
    assert parse_k("1:3,9") == [1, 2, 3, 9]
