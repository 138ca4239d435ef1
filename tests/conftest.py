"""Session-wide test isolation: every test process gets its own ROS 2 domain on localhost only.

A free ``ROS_DOMAIN_ID`` is claimed with an exclusive lock file
(:func:`mrfob_tools.ros_domains.use_own_domain`), held for the whole session, so two test
runs on one machine (two developers, CI beside a session) and the pytest-xdist workers of one
run never see each other's nodes; discovery is limited to this host. Child processes
(``ros2 run ...``) inherit both.
"""

from __future__ import annotations

import os
import signal

import pytest

from mrfob_tools.ros_domains import use_own_domain

_claim = None  # this process's domain, held for the whole session
# The longest test files first, so that under pytest-xdist (a file at a time to whichever
# worker runs out of work) no worker starts one of them while the others run out. Ranked by
# how long each takes beside the real-time tests at nice 19, where a worker gets about a
# quarter of a core: its CPU time (simulations, node runs) x 3, or its own wall time if that
# is longer (processes started and awaited, timeouts run out), each file run alone by
# `pytest FILE`. The others keep their order.
_LONG_FIRST = ('integration/test_experiment.py', 'identification/test_identification_runs.py',
               'tools/test_analyze_bag.py', 'tuning/test_tune_cli.py',
               'faults/test_startup_input.py', 'cli/test_ros2_param_once.py',
               'tools/test_bringup.py', 'faults/test_shm_reclaim.py', 'tuning/test_close_loop.py',
               'cli/test_ros2_topic.py', 'integration/test_multiprocess.py',
               'faults/test_security.py', 'faults/test_corrupt_bags.py',
               'cli/test_ros2_lifecycle.py', 'cli/test_ros2_bag.py',
               'control/test_net_friction.py', 'cli/test_ros2_cli.py',
               'tools/test_fig7_claims.py', 'integration/test_lockstep.py',
               'control/test_passivity_time_domain.py', 'cli/test_ros2_daemon.py')
_worker_domains: dict[str, str] = {}  # pytest-xdist controller: worker id -> its domain


def pytest_configure(config) -> None:
    """Claim a domain before any test (or any node) starts; clear dead DDS segments."""
    # A session started in the background of a script (scripts/test_suite's parallel one, a
    # CI runner) inherits SIGINT ignored, and so would every process the tests start: a plain
    # Python child then outlives its SIGINT and is killed only at the end of stop_groups'
    # grace (10 s). The tests' children get SIGINT as from a terminal
    # (tests/tools/test_processes.py::test_sigint_stops_the_whole_group_at_once).
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        from mrfob_tools.processes import clean_dead_dds_segments
    except ImportError:  # not built yet: the tests that need it say so
        pass
    else:
        clean_dead_dds_segments()  # left by SIGKILLed nodes of earlier runs
    global _claim
    # Every pytest-xdist worker is a process of its own and claims its own domain here (the
    # one it inherits from the controller is skipped: held by the controller).
    _claim = use_own_domain()


def pytest_collection_modifyitems(session, config, items) -> None:
    """Under pytest-xdist, start the longest files first (see _LONG_FIRST)."""
    if getattr(config, 'workerinput', None) is None:
        return

    def rank(item) -> int:
        path = item.nodeid.split('::', 1)[0].removeprefix('tests/')
        return _LONG_FIRST.index(path) if path in _LONG_FIRST else len(_LONG_FIRST)

    items.sort(key=rank)  # stable: each file's tests keep their order


def pytest_sessionfinish(session) -> None:
    """Hand the xdist controller this worker's domain; there, fail if two workers shared one."""
    output = getattr(session.config, 'workeroutput', None)
    if output is not None:
        output['ros_domain_id'] = os.environ['ROS_DOMAIN_ID']
    if len(set(_worker_domains.values())) < len(_worker_domains):
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error) -> None:
    """On the pytest-xdist controller: note the domain each worker ran in."""
    domain = getattr(node, 'workeroutput', {}).get('ros_domain_id')
    if domain is not None:
        _worker_domains[node.gateway.id] = domain


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    """Name each worker's domain (they must differ: runs never see each other's nodes)."""
    if _worker_domains:
        terminalreporter.write_line('ROS_DOMAIN_ID per worker: ' + ', '.join(
            f'{w}={d}' for w, d in sorted(_worker_domains.items())))
        if len(set(_worker_domains.values())) < len(_worker_domains):
            terminalreporter.write_line('error: two workers shared a ROS domain', red=True)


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
