"""The ``analysis`` extra: the training path never imports it, and a missing package of it is one
clear line at ``curriculum-rl-analyze`` (which command, what to install)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from curriculum_rl.analysis.cli import main
from curriculum_rl.analysis.extra import INSTALL, PACKAGES, MissingAnalysisDependency


def _block(monkeypatch, package: str, *reimported: str) -> None:
    """Make ``import <package>`` (and its submodules) fail, and drop ``reimported`` analysis
    modules so they import again under the block; all restored after the test."""
    for name in [n for n in sys.modules if n == package or n.startswith(package + ".")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, package, None)
    for name in reimported:
        monkeypatch.delitem(sys.modules, f"curriculum_rl.analysis.{name}", raising=False)


def _one_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_the_training_path_imports_no_package_of_the_extra():
    # Every module but the analyses' (the console script, trainer, evaluation, sb3 import, ...)
    # and every installed task plugin. At run time tensordict imports h5py only if installed.
    code = (
        "import importlib, pkgutil, sys\n"
        "import curriculum_rl, curriculum_rl_tasks\n"
        "from curriculum_rl.registry import list_tasks, load_task\n"
        "for pkg in (curriculum_rl, curriculum_rl_tasks):\n"
        "    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
        "        if not m.name.startswith('curriculum_rl.analysis'):\n"
        "            importlib.import_module(m.name)\n"
        "tasks = [load_task(name) for name in list_tasks()]\n"
        f"extra = {sorted(PACKAGES)!r}\n"
        "loaded = [m for m in extra if any(k.split('.')[0] == m for k in sys.modules)]\n"
        "assert len(tasks) >= 6 and not loaded, (len(tasks), loaded)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_command_without_h5py_says_which_command_and_what_to_install(
    tmp_path, monkeypatch, capsys
):
    _block(monkeypatch, "h5py", "rollout_format", "reader", "writer", "dataset", "report_sections")
    code = main(["synergies", str(tmp_path / "rollouts.h5"), "--out", str(tmp_path / "out")])
    assert code == 2
    line = _one_line(capsys)
    assert line.startswith("curriculum-rl-analyze synergies: error: ")
    assert "needs h5py, which is not installed" in line and line.endswith(INSTALL)


def test_tangling_without_scipy(write_dataset, tmp_path, monkeypatch, capsys):
    rng = np.random.default_rng(0)
    ds = write_dataset([({"action": rng.normal(size=(30, 3))}, {}) for _ in range(2)])
    ds.close()
    _block(monkeypatch, "scipy", "tangling")
    assert main(["tangling", str(ds.path), "--out", str(tmp_path / "out")]) == 2
    line = _one_line(capsys)
    assert line.startswith("curriculum-rl-analyze tangling: error: tangling ")
    assert "needs scipy, which is not installed" in line and line.endswith(INSTALL)


def test_decoding_without_scikit_learn_raises_an_import_error_with_the_install_line(monkeypatch):
    from curriculum_rl.analysis.decoding import linear_decoding

    _block(monkeypatch, "sklearn")
    with pytest.raises(ImportError, match="needs scikit-learn, which is not installed") as info:
        linear_decoding(np.ones((10, 2)), np.arange(10.0))
    assert isinstance(info.value, MissingAnalysisDependency) and INSTALL in str(info.value)


@pytest.mark.parametrize("missing", ["sklearn.svm", "not_a_dependency"])
def test_only_the_extras_packages_become_one_line(missing, tmp_path, monkeypatch, capsys):
    def fails(args):
        raise ModuleNotFoundError(f"No module named {missing!r}", name=missing)

    monkeypatch.setattr("curriculum_rl.analysis.cli._synergies", fails)
    argv = ["synergies", str(tmp_path / "x.h5"), "--out", str(tmp_path)]
    if missing == "not_a_dependency":  # a bug, not an install problem: the traceback stays
        with pytest.raises(ModuleNotFoundError):
            main(argv)
        return
    assert main(argv) == 2
    assert _one_line(capsys) == (
        "curriculum-rl-analyze synergies: error: this command needs scikit-learn, which is not "
        f"installed: {INSTALL}"
    )
    with pytest.raises(ModuleNotFoundError):
        main(["--debug", *argv])
