"""Fixtures of the fault suite (helpers in fault_helpers.py, importable by the test modules)."""

from __future__ import annotations

from fault_helpers import Processes, RosHarness
import pytest


@pytest.fixture
def ros():
    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()


@pytest.fixture
def processes(tmp_path):
    procs = Processes(tmp_path)
    try:
        yield procs
    finally:
        procs.stop_all()
