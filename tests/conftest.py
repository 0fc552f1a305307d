"""Shared test setup: one torch thread (2-core CI machines thrash otherwise), test fixtures."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).parent
# Test-only plugins (tests/fixtures) must be importable here and in spawned worker processes.
sys.path.insert(0, str(TESTS_DIR / "fixtures"))


@pytest.fixture(autouse=True, scope="session")
def _one_torch_thread():
    import torch

    torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _cwd_in_tmp(tmp_path, monkeypatch):
    # Hydra and MuJoCo write into the working directory (outputs/, MUJOCO_LOG.TXT).
    monkeypatch.chdir(tmp_path)
