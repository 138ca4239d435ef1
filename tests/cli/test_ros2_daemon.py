"""The graph daemon: ``ros2 daemon start|status|stop`` and the same answers without it."""

from __future__ import annotations

import re

import pytest

from .conftest import running_reference
from .helpers import NODE_TIMEOUT, run_ros2


@pytest.fixture(scope='module')
def reference(ros2_exe, cli_env):
    """Run a reference node with offset 0.4 N m."""
    yield from running_reference(ros2_exe, cli_env, 'offset:=0.4')


def _daemon(ros2_exe, env, verb):
    result = run_ros2(ros2_exe, env, 'daemon', verb)
    return result.returncode, result.stdout, result.stderr


def test_start_status_stop(ros2_exe, cli_env, reference):
    """Each verb prints ros2cli's line for the state it finds, exit status 0."""
    _daemon(ros2_exe, cli_env, 'stop')
    assert _daemon(ros2_exe, cli_env, 'status') == (0, 'The daemon is not running\n', '')
    assert _daemon(ros2_exe, cli_env, 'stop') == (0, 'The daemon is not running\n', '')
    assert _daemon(ros2_exe, cli_env, 'start') == (0, 'The daemon has been started\n', '')
    assert _daemon(ros2_exe, cli_env, 'start') == (0, 'The daemon is already running\n', '')
    assert _daemon(ros2_exe, cli_env, 'status') == (0, 'The daemon is running\n', '')
    # the daemon's node is the graph view's hidden node
    result = run_ros2(ros2_exe, cli_env, 'node', 'list', '-a')
    assert any(re.fullmatch(r'/_ros2cli_\d+', n) for n in result.stdout.splitlines())
    assert _daemon(ros2_exe, cli_env, 'stop') == (0, 'The daemon has been stopped\n', '')
    assert _daemon(ros2_exe, cli_env, 'status') == (0, 'The daemon is not running\n', '')


def test_a_graph_verb_starts_the_daemon(ros2_exe, cli_env, reference):
    """With no daemon running, `param get` answers and leaves a daemon for the next call."""
    _daemon(ros2_exe, cli_env, 'stop')
    result = run_ros2(ros2_exe, cli_env, 'param', 'get', 'reference', 'offset',
                      '--timeout', NODE_TIMEOUT)
    assert (result.returncode, result.stdout) == (0, 'Double value is: 0.4\n')
    assert _daemon(ros2_exe, cli_env, 'status') == (0, 'The daemon is running\n', '')


@pytest.mark.parametrize('args', [
    ('node', 'list'),
    ('param', 'get', 'reference', 'offset', '--timeout', NODE_TIMEOUT),
    ('topic', 'info', '/tau_ref'),
    ('param', 'list', 'reference', '--filter', 'off.*'),
])
def test_no_daemon_answers_the_same(ros2_exe, cli_env, reference, args):
    """--no-daemon discovers in the command's own process and prints what the daemon gives."""
    with_daemon = run_ros2(ros2_exe, cli_env, *args)
    alone = run_ros2(ros2_exe, cli_env, *args, '--no-daemon')
    assert with_daemon.returncode == 0, with_daemon.stderr
    assert (alone.returncode, alone.stdout, alone.stderr) == (
        0, with_daemon.stdout, with_daemon.stderr)
    assert with_daemon.stdout  # an answer with something in it
