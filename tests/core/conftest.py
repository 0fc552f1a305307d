"""Fixtures of the core tests."""

from __future__ import annotations

import pytest

from tests.helpers import add_test_plugin, require_pointmass


@pytest.fixture
def faulty(monkeypatch):
    """The test-only ``faulty`` task (a point mass that can be made to fail) registered."""
    require_pointmass()
    add_test_plugin(monkeypatch, "faulty", "faulty_task:PLUGIN")
