"""bench/constant_actions.py: the task's statistics under fixed actions, per curriculum stage."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _load():
    spec = importlib.util.spec_from_file_location(
        "constant_actions", REPO / "bench" / "constant_actions.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules["constant_actions"] = module
    spec.loader.exec_module(module)
    return module


def test_relaxed_hand_solves_the_first_target_distance_stage_only(capsys) -> None:
    bench = _load()
    bench.main(
        [
            "--task", "hand_pose", "--curriculum", "target_distance", "--param", "final=paper",
            "--param", "distances=[0.1]", "--constants=-1", "--episodes", "8", "--num-envs", "8",
        ]
    )  # fmt: skip
    rows = {
        tuple(line.split()[:2]): [float(v) for v in line.split()[2:]]
        for line in capsys.readouterr().out.splitlines()[2:]
    }
    assert list(rows) == [
        ("01_distance_0.1", "a=-1"), ("01_distance_0.1", "random"),
        ("02_final", "a=-1"), ("02_final", "random"),
    ]  # fmt: skip
    # Columns: solved_fraction, pose_error, effort. Letting go solves the near targets on every
    # step and none of the control task's; random excitation squeezes the hand.
    assert rows[("01_distance_0.1", "a=-1")][0] == 1.0
    assert rows[("02_final", "a=-1")][0] == 0.0
    assert rows[("01_distance_0.1", "random")][1] > 3.0
    assert rows[("02_final", "a=-1")][2] == pytest.approx(0.0, abs=1e-3)


def test_param_values_are_parsed() -> None:
    bench = _load()
    values = [bench.parse_value(v) for v in ("3", "0.5", "true", "paper", "[0.1, 0.2]")]
    assert values == [3, 0.5, True, "paper", [0.1, 0.2]]
