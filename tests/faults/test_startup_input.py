"""Start-up and runtime input a user types: one line each, never a traceback, never ignored.

- an integer for a double (``-p omega_q:=20``, ``ros2 param set ... omega_q 20``) is that
  double; a value of another wrong type stops the node with one line naming the parameter;
- a name the node does not have (``-p Jr:=0.2``, a misspelt params-file key) is one warning
  naming it and the closest known name, except keys of a params file's ``/**`` section,
  which are meant for every node; a change of an undeclared name is refused naming it;
- every node logs one ``ready:`` line with its essential settings, and a SIGINT at any moment
  of its start-up ends it without a traceback.
"""

from __future__ import annotations

import signal
import subprocess
import time

from fault_helpers import ros2
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from mrfob_control.controller_node import ControllerNode

NODES = [('mrfob_control', 'controller'), ('mrfob_control', 'reference'),
         ('mrfob_sim', 'actuator'), ('mrfob_sim', 'environment')]


def _run_until(args: list[str], needle: str, timeout: float = 60.0) -> tuple[str, int]:
    """Start ``ros2 run ARGS``; once ``needle`` is printed (or it exits), SIGINT it."""
    proc = subprocess.Popen([ros2(), 'run', *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break  # exited
        lines.append(line)
        if needle in line:
            break
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=30)
    return ''.join(lines) + rest, proc.returncode


def _own_lines(out: str) -> list[str]:
    """Output lines of the node, without ros2 run's own '[ros2run]: ...' lines."""
    return [ln for ln in out.splitlines() if ln.strip() and not ln.startswith('[ros2run]')]


@pytest.mark.parametrize(('package', 'executable'), NODES)
def test_each_node_says_ready_in_one_line_and_stops_quietly(package, executable):
    """One 'ready:' line naming timing and rate; SIGINT then exits 0 with no traceback."""
    out, rc = _run_until([package, executable], 'ready:')
    ready = [ln for ln in _own_lines(out) if 'ready:' in ln]
    assert len(ready) == 1 and 'realtime' in ready[0], out
    assert 'Traceback' not in out and 'FATAL' not in out, out
    assert rc == 0, out


def test_integer_for_a_double_is_taken_at_start_up():
    """-p omega_q:=20 (YAML integer) runs with omega_q = 20.0 rad/s, no error."""
    out, rc = _run_until(['mrfob_control', 'controller', '--ros-args', '-p', 'omega_q:=20'],
                         'ready:')
    assert 'omega_q 20 rad/s' in out and 'Traceback' not in out and rc == 0, out


@pytest.mark.parametrize(('arg', 'line'), [
    ('J_r:=abc', "error: J_r = 'abc' is a string, but J_r is a double"),
    ('J_r:=0', 'error: J_r = 0.0 must be > 0'),
    ('mode:=[1, 2]', 'error: mode = [1, 2] is a list, but mode is a string'),
])
def test_a_wrong_start_up_value_stops_the_node_in_one_line(arg, line):
    """A wrong type or a broken rule: exit 2 and exactly one line, naming the parameter."""
    out, rc = _run_until(['mrfob_control', 'controller', '--ros-args', '-p', arg], 'ready:')
    assert rc == 2, out
    assert _own_lines(out) == [line], out


@pytest.mark.parametrize('how', ['-p', 'params-file'])
def test_an_unstable_start_up_setting_stops_the_node_in_one_line(how, tmp_path):
    """omega_q = 1e6 rad/s at 2 kHz (-p or a params file): exit 2, one line, pole and bound."""
    if how == '-p':
        args = ['-p', 'omega_q:=1000000.0']
    else:
        path = tmp_path / 'unstable.yaml'
        path.write_text('controller:\n  ros__parameters:\n    omega_q: 1000000.0\n')
        args = ['--params-file', str(path)]
    out, rc = _run_until(['mrfob_control', 'controller', '--ros-args', *args], 'ready:')
    lines = _own_lines(out)
    assert rc == 2 and len(lines) == 1, out
    assert lines[0].startswith('error: sampled loop unstable at 2000 Hz, no delay: pole at z = '
                               '-549 (|z| = 549 > 1)'), out
    assert 'omega_q < ~3636 rad/s' in lines[0], out


def test_unknown_names_warn_with_the_closest_name_but_shared_keys_do_not(tmp_path):
    """A misspelt -p and params-file key warn once each; a /** key for other nodes is quiet."""
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    profile: square\n'
                      'controller:\n  ros__parameters:\n    omega_qq: 100.0\n')
    out, rc = _run_until(['mrfob_control', 'controller', '--ros-args', '-p', 'Jr:=0.2',
                          '--params-file', str(params)], 'ready:')
    warnings = [ln for ln in _own_lines(out) if 'unknown parameter' in ln]
    assert len(warnings) == 2, out
    assert "unknown parameter 'Jr' given at start-up, ignored (did you mean J_r?)" in out
    assert "unknown parameter 'omega_qq' given at start-up, ignored (did you mean omega_q?)" \
        in out
    assert 'profile' not in out and rc == 0, out


def test_runtime_set_of_an_undeclared_name_and_of_an_integer(ros):
    """Over the parameter service: 'J_R' is refused naming it and J_r; 20 sets omega_q = 20.0."""
    ctl = ros.add(ControllerNode(context=ros.context,
                                 parameter_overrides=[Parameter('rate_hz', value=200.0)]))
    from rclpy.node import Node
    client = AsyncParameterClient(ros.add(Node('client', context=ros.context)), 'controller')
    assert ros.spin_until(client.services_are_ready, timeout=20.0)
    results = []
    for p in (Parameter('J_R', value=1.0), Parameter('omega_q', value=20)):
        future = client.set_parameters([p])
        assert ros.spin_until(future.done, timeout=20.0)
        results.append(future.result().results[0])
    assert not results[0].successful
    assert results[0].reason == 'J_R is not a parameter of /controller (did you mean J_r?)'
    assert results[1].successful, results[1].reason
    assert ctl.get_parameter('omega_q').value == 20.0
    assert ctl.core.params[0].omega_q == 20.0
