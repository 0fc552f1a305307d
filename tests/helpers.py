"""Helpers shared by tests: composing run configs, running the CLI and registering test-only
plugins."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest
from omegaconf import DictConfig

from curriculum_rl import registry

# The command line, run as users run it (a fresh interpreter).
CLI = [sys.executable, "-m", "curriculum_rl.cli"]


def run_cli(*args, cwd=None, env=None, check=True, cmd=CLI):
    """Run the CLI with ``args``; with ``check``, a non-zero exit fails with its output."""
    out = subprocess.run(
        [*cmd, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=600
    )
    if check and out.returncode != 0:
        raise AssertionError(f"exit {out.returncode}\nstdout:\n{out.stdout}\nstderr:\n{out.stderr}")
    return out


# Small, fast settings for mechanics tests on the point mass (seconds per run).
TINY = [
    "collector.num_envs=8",
    "eval.num_envs=8",
    "eval.episodes=8",
    "eval.every_frames=800",
    "checkpoint.every_frames=1600",
    "algo.minibatch_size=200",
    "algo.epochs=1",
    "logger.progress=false",
    "logger.plot=false",
]


def compose(overrides: list[str]) -> DictConfig:
    """The run config Hydra would build for these command-line overrides."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module

    from curriculum_rl.config.overrides import open_subtrees
    from curriculum_rl.config.registration import register_configs

    register_configs()
    with initialize_config_module("curriculum_rl.conf", version_base=None):
        return hydra_compose("config", overrides=open_subtrees(overrides))


def add_test_plugin(monkeypatch, name: str, value: str) -> None:
    """Make ``name`` resolvable by ``load_task`` as if an installed package declared it."""
    found = registry._entry_points()
    found[name] = EntryPoint(name=name, value=value, group=registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "_entry_points", lambda: dict(found))


def require_pointmass() -> None:
    """Skip (saying why) when the example plugin is not installed."""
    from curriculum_rl import list_tasks

    if "pointmass" not in list_tasks():
        pytest.skip("the example plugin is not installed: pip install -e examples/pointmass")


def reference_policy_dir() -> Path:
    """The authors' SDS step-01 policy (``../shared/reference/sds-step01-policy`` beside the
    checkout, or ``$CURRICULUM_RL_REFERENCE_POLICY``); skips, saying why, where it is absent."""
    import os

    default = Path(__file__).resolve().parents[1].parent / "shared/reference/sds-step01-policy"
    path = Path(os.environ.get("CURRICULUM_RL_REFERENCE_POLICY", default))
    if not (path / "policy.pth").is_file() or not (path / "env.pkl").is_file():
        pytest.skip(
            f"the authors' step-01 policy is not at {path} (policy.pth + env.pkl); set "
            "CURRICULUM_RL_REFERENCE_POLICY to its folder"
        )
    return path


class RunsCode:
    """Pickles as a call of ``os.system("touch <marker>")``: loading it runs code, unless the
    loader refuses it (the marker file tells)."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        import os

        return (os.system, (f"touch {self.marker}",))
