"""Fixtures of the fault suite (helpers in fault_helpers.py, importable by the test modules)."""

from __future__ import annotations

from fault_helpers import Processes
import pytest

# The ``ros`` fixture (in-process nodes) comes from tests/conftest.py.


@pytest.fixture
def processes(tmp_path):
    procs = Processes(tmp_path)
    try:
        yield procs
    finally:
        procs.stop_all()
