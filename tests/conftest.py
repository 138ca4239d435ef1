"""Session-wide test isolation: every test run gets its own ROS 2 domain on localhost only.

A free ``ROS_DOMAIN_ID`` is claimed with an exclusive lock file, held for the whole session, so
two test runs on one machine (two developers, CI beside a session) never see each other's
nodes; discovery is limited to this host. Child processes (``ros2 run ...``) inherit both.
"""

from __future__ import annotations

import fcntl
import os
import tempfile

import pytest

# Domain ids 1..100 keep the DDS ports inside the range valid on Linux (0..101).
_DOMAIN_IDS = range(1, 101)
_lock_file = None


def _claim_domain_id() -> int:
    global _lock_file
    lock_dir = os.path.join(tempfile.gettempdir(), 'mrfob-ros-domains')
    os.makedirs(lock_dir, exist_ok=True)
    start = os.getpid() % len(_DOMAIN_IDS)
    for offset in range(len(_DOMAIN_IDS)):
        domain_id = _DOMAIN_IDS[(start + offset) % len(_DOMAIN_IDS)]
        handle = open(os.path.join(lock_dir, f'{domain_id}.lock'), 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _lock_file = handle  # kept open: the lock lasts as long as this process
        return domain_id
    msg = f'no free ROS_DOMAIN_ID in {_DOMAIN_IDS.start}..{_DOMAIN_IDS.stop - 1}'
    raise RuntimeError(msg)


def pytest_configure(config) -> None:
    """Claim a domain before any test (or any node) starts; clear dead DDS segments."""
    try:
        from mrfob_tools.processes import clean_dead_dds_segments
    except ImportError:  # not built yet: the tests that need it say so
        pass
    else:
        clean_dead_dds_segments()  # left by SIGKILLed nodes of earlier runs
    domain_id = _claim_domain_id()
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)
    os.environ.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy; the range above rules


def pytest_report_header(config) -> str:
    """Show the claimed domain in the test header, to tell runs apart."""
    return (f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID")} '
            f'ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")}')


@pytest.fixture
def ros():
    """Real nodes in this process on one executor (see tests/ros_harness.py)."""
    pytest.importorskip('rclpy', reason='needs rclpy and the built workspace (run: make test)')
    from ros_harness import RosHarness  # tests/ is on sys.path as this conftest's folder

    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()
