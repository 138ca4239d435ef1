"""Fixtures for the ``ros2`` command tests: the executable, an isolated environment, a live node.

Every ``ros2`` call is a subprocess of the installed console script (``shutil.which('ros2')``).
Nodes run in their own session so that a signal meant for them never reaches pytest.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from collections.abc import Iterator
from pathlib import Path

from mrfob_tools.processes import start_group
from mrfob_tools.ros_domains import claim_domain_ids
import pytest

from .helpers import REFERENCE_PACKAGE, run_ros2, wait_until

PROBE_PACKAGE = 'ros2_pip_cli_probe'

# Executables of the throwaway ament package used to test `ros2 run` itself (POSIX sh).
_PROBE_EXECUTABLES = {
    'exit_with': '#!/bin/sh\necho "args: $*"\nexit "${1:-0}"\n',
    'trap_signals': (
        '#!/bin/sh\n'
        "trap 'echo caught INT; exit 42' INT\n"
        "trap 'echo caught TERM; exit 43' TERM\n"
        'echo ready\n'
        'while true; do sleep 0.05; done\n'
    ),
}


@pytest.fixture(scope='session')
def ros2_exe() -> str:
    """Path of the installed ``ros2`` command; the test fails if there is none."""
    path = shutil.which('ros2')
    if path is None:
        pytest.fail(
            'no `ros2` on PATH: install devtools/ros2_pip into the environment '
            '(pip install --no-deps -e devtools/ros2_pip) or run `make setup`', pytrace=False)
    return path


@pytest.fixture(scope='session')
def probe_prefix(tmp_path_factory) -> Path:
    """Throwaway ament prefix holding package ``ros2_pip_cli_probe`` and its executables."""
    prefix = tmp_path_factory.mktemp('ament_prefix')
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PROBE_PACKAGE
    marker.parent.mkdir(parents=True)
    marker.write_text('')
    lib = prefix / 'lib' / PROBE_PACKAGE
    lib.mkdir(parents=True)
    for name, text in _PROBE_EXECUTABLES.items():
        (lib / name).write_text(text)
        (lib / name).chmod(0o755)
    (lib / 'not_executable').write_text('#!/bin/sh\nexit 0\n')  # mode 0644: must be ignored
    return prefix


@pytest.fixture(scope='module', autouse=True)
def cli_domain() -> Iterator[int]:
    """Give each module a ROS domain of its own (``ROS_DOMAIN_ID`` while it runs).

    These tests list the graph (``ros2 node list``, ``lifecycle nodes --count-nodes``): a node
    that an earlier test file of this process stopped may not have left the discovery data
    yet, which depends on the order the files ran in (pytest-xdist changes it). The
    in-process harness (``ros``) and every ``ros2`` subprocess use this domain.
    """
    with claim_domain_ids(1) as claim, pytest.MonkeyPatch.context() as patch:
        patch.setenv('ROS_DOMAIN_ID', str(claim.ids[0]))
        yield claim.ids[0]


@pytest.fixture(scope='module')
def cli_env(probe_prefix: Path, cli_domain: int) -> dict[str, str]:
    """Environment for ``ros2`` subprocesses: this module's domain, probe prefix on the index."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(cli_domain)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        p for p in (str(probe_prefix), env.get('AMENT_PREFIX_PATH', '')) if p)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture(scope='module', autouse=True)
def _stop_the_daemon(ros2_exe: str, cli_env: dict[str, str]) -> Iterator[None]:
    """After the module, stop the graph daemon of its domain (if its calls started one)."""
    yield
    run_ros2(ros2_exe, cli_env, 'daemon', 'stop')


def start_ros2(ros2_exe: str, env: dict[str, str], *args: str) -> subprocess.Popen:
    """Start ``ros2 <args>`` in a new session with text pipes for stdout and stderr."""
    return start_group([ros2_exe, *args], env=env, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)


def stop(process: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 15.0):
    """Send ``sig`` to ``process`` only, wait, kill on timeout; return (rc, stdout, stderr)."""
    if process.poll() is None:
        process.send_signal(sig)
    try:
        out, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        out, err = process.communicate()
        pytest.fail(f'process did not stop within {timeout} s of signal {sig}:\n{out}\n{err}')
    return process.returncode, out, err


def running_node(ros2_exe: str, env: dict[str, str], executable: str, node_name: str,
                 probe_parameter: str, *ros_args: str) -> Iterator[subprocess.Popen]:
    """``ros2 run mrfob_control <executable> --ros-args <ros_args>``, ready for parameter calls.

    A generator for a fixture: yields the process once ``ros2 param get <node_name>
    <probe_parameter> --include-hidden-nodes`` answers (the name may be hidden), stops it when
    resumed (also when a ``ros2`` call timed out: no node is left behind on the domain).
    """
    process = start_ros2(ros2_exe, env, 'run', REFERENCE_PACKAGE, executable,
                         '--ros-args', *ros_args)

    def ready() -> bool:
        if process.poll() is not None:
            out, err = process.communicate()
            pytest.fail(
                f'`ros2 run {REFERENCE_PACKAGE} {executable}` exited with {process.returncode} '
                f'(is the workspace built and sourced?):\n{out}\n{err}', pytrace=False)
        result = run_ros2(ros2_exe, env, 'param', 'get', node_name, probe_parameter,
                          '--include-hidden-nodes', '--timeout', '5')
        return result.returncode == 0

    try:
        if not wait_until(ready, timeout=30.0):
            pytest.fail(f'{node_name} node did not answer `ros2 param get` within 30 s')
        yield process
    finally:
        stop(process)


def running_reference(ros2_exe: str, env: dict[str, str],
                      *params: str) -> Iterator[subprocess.Popen]:
    """``ros2 run mrfob_control reference`` with ``-p`` ``params``, ready for parameter calls."""
    ros_args = [a for param in params for a in ('-p', param)]
    yield from running_node(ros2_exe, env, 'reference', 'reference', 'offset', *ros_args)


@pytest.fixture(scope='module')
def reference_node(ros2_exe: str, cli_env: dict[str, str]) -> Iterator[subprocess.Popen]:
    """``ros2 run mrfob_control reference`` with offset 0.25 N m, ready for parameter calls."""
    yield from running_reference(ros2_exe, cli_env, 'offset:=0.25', 'amplitude:=1.0',
                                 'profile:=sine')
