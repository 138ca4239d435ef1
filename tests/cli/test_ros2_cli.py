"""End-to-end tests of the installed ``ros2`` command (devtools/ros2_pip) against live nodes.

Expected texts are ros2cli 0.32 (Jazzy) messages, and rclpy's own rejection reasons.
"""

from __future__ import annotations

import os
import signal

import pytest
import yaml

from .conftest import PROBE_PACKAGE, running_node, start_ros2, stop
from .helpers import NODE_TIMEOUT, REFERENCE_PACKAGE, run_beside, run_ros2, wait_until


def _param(ros2_exe, env, verb, *args):
    return run_ros2(ros2_exe, env, 'param', verb, *args, '--timeout', NODE_TIMEOUT)


# --------------------------------------------------------------------------- ros2 param


def test_set_then_get_double(ros2_exe, cli_env, reference_node):
    """Setting amplitude to 1.5 N m succeeds and reads back as ros2cli's 'Double value is: 1.5'."""
    result = _param(ros2_exe, cli_env, 'set', 'reference', 'amplitude', '1.5')
    assert (result.returncode, result.stdout, result.stderr) == (
        0, 'Set parameter successful\n', '')
    result = _param(ros2_exe, cli_env, 'get', 'reference', 'amplitude')
    assert (result.returncode, result.stdout) == (0, 'Double value is: 1.5\n')
    result = _param(ros2_exe, cli_env, 'get', '/reference', 'amplitude', '--hide-type')
    assert (result.returncode, result.stdout) == (0, '1.5\n')


def test_set_then_get_string(ros2_exe, cli_env, reference_node):
    """A plain word is typed as a string: profile 'square' reads back as 'String value is:'."""
    result = _param(ros2_exe, cli_env, 'set', 'reference', 'profile', 'square')
    assert (result.returncode, result.stdout) == (0, 'Set parameter successful\n')
    result = _param(ros2_exe, cli_env, 'get', 'reference', 'profile')
    assert (result.returncode, result.stdout) == (0, 'String value is: square\n')


def test_rejected_out_of_range_keeps_value(ros2_exe, cli_env, reference_node):
    """Frequency -1.0 Hz is outside [0, 1e4]: rclpy's reason on stderr, value unchanged."""
    assert _param(ros2_exe, cli_env, 'set', 'reference', 'frequency', '2.5').returncode == 0
    result = _param(ros2_exe, cli_env, 'set', 'reference', 'frequency', '-1.0')
    # ros2cli reports a rejected set on stderr but keeps exit status 0.
    assert (result.returncode, result.stdout) == (0, '')
    assert result.stderr == (
        'Setting parameter failed: Parameter frequency out of range '
        'Min: 0.0, Max: 10000.0, value: -1.0\n')
    result = _param(ros2_exe, cli_env, 'get', 'reference', 'frequency')
    assert result.stdout == 'Double value is: 2.5\n'


def test_rejected_unknown_profile_reports_node_reason(ros2_exe, cli_env, reference_node):
    """An unknown profile is refused by the node's callback and its reason is printed verbatim."""
    result = _param(ros2_exe, cli_env, 'set', 'reference', 'profile', 'bogus')
    assert result.returncode == 0
    assert result.stdout == ''
    assert result.stderr.startswith('Setting parameter failed: invalid reference: ')
    assert "'bogus'" in result.stderr


def test_integer_string_is_taken_as_the_double(ros2_exe, cli_env, reference_node):
    """'3' parses (YAML) as an integer; the node takes it as 3.0 for its double offset."""
    result = _param(ros2_exe, cli_env, 'set', 'reference', 'offset', '3')
    assert (result.returncode, result.stdout, result.stderr) == (
        0, 'Set parameter successful\n', '')
    result = _param(ros2_exe, cli_env, 'get', 'reference', 'offset')
    assert result.stdout == 'Double value is: 3.0\n'
    result = _param(ros2_exe, cli_env, 'set', 'reference', 'offset', 'high')
    assert result.stderr == (
        "Setting parameter failed: Wrong parameter type, expected 'Type.DOUBLE' "
        "got 'Type.STRING'\n")


def test_unstable_omega_q_is_refused_with_the_pole_and_the_bound(ros2_exe, cli_env):
    """`ros2 param set /controller omega_q 1000000.0` at 2 kHz (issue 28): refused in one line.

    The reason names the loop's pole and the bound; omega_q keeps its value.
    """
    for _ in running_node(ros2_exe, cli_env, 'controller', 'controller', 'omega_q'):
        result = _param(ros2_exe, cli_env, 'set', '/controller', 'omega_q', '1000000.0')
        assert (result.returncode, result.stdout) == (0, '')
        assert result.stderr == (
            'Setting parameter failed: sampled loop unstable at 2000 Hz, no delay: pole at z = '
            '-549 (|z| = 549 > 1) with the spring end free (tau_e = 0); the loop needs J_r '
            'omega_q T < 2 J_m: 77 >= 0.28 kg m^2, i.e. omega_q < ~3636 rad/s at J_r = 0.154 '
            'kg m^2\n')
        result = _param(ros2_exe, cli_env, 'get', '/controller', 'omega_q')
        assert result.stdout == 'Double value is: 125.66370614359172\n'


def test_set_of_an_undeclared_name_names_it(ros2_exe, cli_env, reference_node):
    """A misspelt name is refused naming it and the closest parameter, exit status 0."""
    result = _param(ros2_exe, cli_env, 'set', 'reference', 'ofset', '0.5')
    assert (result.returncode, result.stdout) == (0, '')
    assert result.stderr == ('Setting parameter failed: ofset is not a parameter of '
                             '/reference (did you mean offset?)\n')


def test_missing_node_and_parameter(ros2_exe, cli_env, reference_node):
    """A missing node gives 'Node not found', an undeclared one 'Parameter not set', status 1."""
    result = run_ros2(ros2_exe, cli_env, 'param', 'get', 'no_such_node', 'offset',
                      '--spin-time', '0.5', '--timeout', '1')
    assert (result.returncode, result.stdout, result.stderr) == (1, '', 'Node not found\n')
    result = _param(ros2_exe, cli_env, 'get', 'reference', 'no_such_parameter')
    assert (result.returncode, result.stdout, result.stderr) == (1, '', 'Parameter not set\n')


def test_list_with_type_and_filter(ros2_exe, cli_env, reference_node):
    """List shows declared names indented by two; --filter and --param-type narrow, type them."""
    result = run_ros2(ros2_exe, cli_env, 'param', 'list', 'reference', '--spin-time', '10')
    assert result.returncode == 0
    names = result.stdout.splitlines()
    for name in ('amplitude', 'frequency', 'offset', 'profile', 'rate_hz', 'use_sim_time'):
        assert f'  {name}' in names
    assert names == sorted(names)
    result = run_ros2(ros2_exe, cli_env, 'param', 'list', 'reference', '--param-type',
                      '--filter', 'freq.*', '--spin-time', '10')
    assert result.stdout == '  frequency (type: double)\n  frequency_end (type: double)\n'


def test_describe_layout(ros2_exe, cli_env, reference_node):
    """Describe prints name, type, description, the range and the integer rule as ros2cli would."""
    result = _param(ros2_exe, cli_env, 'describe', 'reference', 'frequency')
    assert result.returncode == 0
    assert result.stdout == (
        'Parameter name: frequency\n'
        '  Type: double\n'
        '  Description: square/sine frequency, chirp start frequency f0 [Hz]\n'
        '  Constraints:\n'
        '    Min value: 0.0\n'
        '    Max value: 10000.0\n'
        '    Additional constraints: an integer is taken as this double\n')


def test_dump_edit_load_round_trip(ros2_exe, cli_env, reference_node, tmp_path):
    """A dumped file with offset edited to -0.75 N m loads back and get returns -0.75."""
    assert _param(ros2_exe, cli_env, 'set', 'reference', 'offset', '0.25').returncode == 0
    result = _param(ros2_exe, cli_env, 'dump', 'reference')
    assert result.returncode == 0
    assert result.stdout.startswith('/reference:\n  ros__parameters:\n')
    dumped = yaml.safe_load(result.stdout)
    params = dumped['/reference']['ros__parameters']
    assert params['offset'] == 0.25
    assert params['rate_hz'] == 100.0
    params['offset'] = -0.75
    path = tmp_path / 'reference.yaml'
    path.write_text(yaml.safe_dump(dumped))
    result = _param(ros2_exe, cli_env, 'load', 'reference', str(path))
    assert result.returncode == 0
    assert 'Set parameter offset successful' in result.stdout.splitlines()
    result = _param(ros2_exe, cli_env, 'get', 'reference', 'offset')
    assert result.stdout == 'Double value is: -0.75\n'


def test_bad_usage_is_argparse_error(ros2_exe, cli_env):
    """A set without name and value is an argparse usage error with exit status 2."""
    result = run_ros2(ros2_exe, cli_env, 'param', 'set', 'reference')
    assert result.returncode == 2
    assert result.stderr.startswith('usage: ros2 param set')
    assert result.stderr.endswith(
        'ros2 param set: error: the following arguments are required: parameter_name, value\n')


# --------------------------------------------------------------------------- ros2 run


def test_run_missing_package_and_executable(ros2_exe, cli_env):
    """Unknown package, unknown executable and a non-executable file each fail with status 1."""
    result = run_ros2(ros2_exe, cli_env, 'run', 'no_such_package_xyz', 'x')
    assert (result.returncode, result.stderr) == (1, "Package 'no_such_package_xyz' not found\n")
    result = run_ros2(ros2_exe, cli_env, 'run', PROBE_PACKAGE, 'no_such_executable')
    assert (result.returncode, result.stderr) == (1, 'No executable found\n')
    result = run_ros2(ros2_exe, cli_env, 'run', PROBE_PACKAGE, 'not_executable')
    assert (result.returncode, result.stderr) == (1, 'No executable found\n')
    result = run_ros2(ros2_exe, cli_env, 'run', REFERENCE_PACKAGE, 'no_such_executable')
    assert (result.returncode, result.stderr) == (1, 'No executable found\n')


def test_run_forwards_argv_and_exit_status(ros2_exe, cli_env):
    """Arguments reach the child unchanged and its status 7 becomes ros2's status."""
    result = run_ros2(ros2_exe, cli_env, 'run', PROBE_PACKAGE, 'exit_with', '7', '--ros-args',
                      '-p', 'x:=1')
    assert result.returncode == 7
    assert result.stdout == (
        'args: 7 --ros-args -p x:=1\n[ros2run]: Process exited with failure 7\n')
    result = run_ros2(ros2_exe, cli_env, 'run', PROBE_PACKAGE, 'exit_with', '0')
    assert (result.returncode, result.stdout) == (0, 'args: 0\n')
    result = run_ros2(ros2_exe, cli_env, 'run', '--prefix', 'echo PREFIX', PROBE_PACKAGE,
                      'exit_with', '5')
    assert result.returncode == 0
    assert result.stdout.startswith('PREFIX ')
    assert result.stdout.rstrip().endswith(f'lib/{PROBE_PACKAGE}/exit_with 5')


@pytest.mark.parametrize(('sig', 'word', 'status'), [
    (signal.SIGINT, 'INT', 42), (signal.SIGTERM, 'TERM', 43)])
def test_run_forwards_signal_to_child(ros2_exe, cli_env, sig, word, status):
    """A signal sent to `ros2 run` alone reaches the child, whose trap exit status is returned."""
    process = start_ros2(ros2_exe, cli_env, 'run', PROBE_PACKAGE, 'trap_signals')
    first = process.stdout.readline()
    assert first == 'ready\n'
    rc, out, err = stop(process, sig)
    assert rc == status
    assert f'[ros2run]: Received signal:  {signal.strsignal(sig)}\n' in out
    assert f'caught {word}\n' in out
    assert out.endswith(f'[ros2run]: Process exited with failure {status}\n')


@pytest.mark.serial  # a 2 kHz node stopped mid-callback
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_mid_callback_stops_a_2khz_node_without_errors(ros2_exe, cli_env, sig):
    """Ctrl-C (the whole process group) on a 2 kHz actuator: exit 0, nothing on stderr.

    At 2 kHz the signal mostly lands inside a timer callback; with rclpy's own handlers it
    raised there and printed "[FATAL] Exception in 'timers' callback" 4 times in 6.
    """
    def running(process) -> bool:
        return process.poll() is not None or run_ros2(
            ros2_exe, cli_env, 'param', 'get', 'actuator', 'rate_hz', '--timeout', '5',
        ).stdout == 'Double value is: 2000.0\n'

    for _ in range(3):
        process = start_ros2(ros2_exe, cli_env, 'run', 'mrfob_sim', 'actuator', '--ros-args',
                             '-p', 'rate_hz:=2000.0', '-p', 'publish_ground_truth:=true')
        assert wait_until(lambda p=process: running(p), timeout=30.0)
        assert process.poll() is None
        os.killpg(process.pid, sig)  # as a terminal's Ctrl-C: ros2 run and the node both
        rc, out, err = stop(process, sig)
        assert rc == 0, err
        # The node's one 'ready:' line and nothing else (no FATAL, no traceback) but, on a
        # loaded machine, the plant's own report that it fell behind wall time.
        assert [ln for ln in err.splitlines() if '] [actuator]: ready: ' not in ln
                and 'the plant fell behind wall time' not in ln] == [], err


def test_sigint_to_ros2_run_stops_reference_cleanly(ros2_exe, cli_env):
    """SIGINT sent to `ros2 run` alone (kill -INT) is forwarded and reference exits with 0.

    The node gets a name of its own: the module's /reference may still run, and answering
    for it would let the signal reach this one while it is still importing.
    """
    process = start_ros2(ros2_exe, cli_env, 'run', REFERENCE_PACKAGE, 'reference',
                         '--ros-args', '-r', '__node:=sigint_reference')
    assert wait_until(
        lambda: process.poll() is not None or run_ros2(
            ros2_exe, cli_env, 'param', 'get', 'sigint_reference', 'rate_hz', '--timeout', '5',
        ).stdout == 'Double value is: 100.0\n',
        timeout=30.0)
    assert process.poll() is None
    rc, out, err = stop(process, signal.SIGINT)
    assert rc == 0, err
    assert out == '[ros2run]: Received signal:  Interrupt\n'
    assert 'Traceback' not in err


def _lossy_parameter_server(ros, lost: int):
    """Start a node whose parameter services never answer the first ``lost`` get requests.

    Return the node and the list of get requests it received. An unanswered request is an
    async callback awaiting a future that never completes: no response is ever sent, as when
    a server drops the response to a client whose response reader it has not matched yet.
    """
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import (DescribeParameters, GetParameters, GetParameterTypes,
                                    ListParameters, SetParameters, SetParametersAtomically)
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.node import Node
    from rclpy.task import Future

    node = ros.add(Node('lossy_params', context=ros.context, start_parameter_services=False))
    requests = []

    async def get(request, response):
        requests.append(list(request.names))
        if len(requests) <= lost:
            await Future()  # never done: this request is never answered
        response.values = [ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                          double_value=2.5)]
        return response

    for srv_type, name in ((DescribeParameters, 'describe_parameters'),
                           (GetParameterTypes, 'get_parameter_types'),
                           (ListParameters, 'list_parameters'),
                           (SetParameters, 'set_parameters'),
                           (SetParametersAtomically, 'set_parameters_atomically')):
        node.create_service(srv_type, f'lossy_params/{name}', lambda _req, resp: resp)
    # Reentrant: an unanswered request must not hold back the next ones.
    node.create_service(GetParameters, 'lossy_params/get_parameters', get,
                        callback_group=ReentrantCallbackGroup())
    return node, requests


def test_param_get_sends_again_when_a_response_is_lost(ros, ros2_exe, cli_env):
    """The first request goes unanswered: the second copy (after 1 s) gets the value."""
    _, requests = _lossy_parameter_server(ros, lost=1)
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'param', 'get', '/lossy_params', 'x',
                               '--timeout', NODE_TIMEOUT)
    assert (rc, out, err) == (0, 'Double value is: 2.5\n', '')
    assert requests == [['x'], ['x']]


def test_param_get_gives_up_with_an_error_when_never_answered(ros, ros2_exe, cli_env):
    """No answer at all: exit 1 after 10 s with a line naming the node (ros2cli hangs)."""
    _, requests = _lossy_parameter_server(ros, lost=1000)
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'param', 'get', '/lossy_params', 'x',
                               '--timeout', NODE_TIMEOUT)
    assert (rc, out) == (1, '')
    assert err == 'No answer from the parameter services of node /lossy_params within 10 s\n'
    assert 9 <= len(requests) <= 10  # one request per second of the 10 s


# --------------------------------------------------------------------------- unknown commands

COMMANDS = "'bag', 'lifecycle', 'node', 'param', 'run', 'topic'"
INVALID = 'ros2: error: argument Call `ros2 <command> -h` for more detailed usage.: invalid choice'


def test_unknown_command_points_launch_users_to_ros2_run(ros2_exe, cli_env):
    """`ros2 launch` fails as argparse does (status 2), listing the commands, with the hint."""
    result = run_ros2(ros2_exe, cli_env, 'launch', 'mrfob_control', 'stack.launch.py')
    assert (result.returncode, result.stdout) == (2, '')
    assert result.stderr.startswith('usage: ros2 ')
    assert result.stderr.splitlines()[-1] == (
        f"{INVALID}: 'launch' (choose from {COMMANDS}); ros2 launch is not available here "
        '(launch and launch_ros are not on PyPI): start each node with '
        '`ros2 run <package> <executable>`')


@pytest.mark.parametrize(('command', 'hint'), [
    ('doctor', '; `ros2 doctor` is a ros2cli command this stand-in does not provide'),
    ('no_such_command', ''),
])
def test_unknown_command_lists_the_commands(ros2_exe, cli_env, command, hint):
    """Another ros2cli command is named as one this stand-in lacks; a made-up one just listed."""
    result = run_ros2(ros2_exe, cli_env, command)
    assert (result.returncode, result.stdout) == (2, '')
    assert result.stderr.splitlines()[-1] == (
        f"{INVALID}: '{command}' (choose from {COMMANDS}){hint}")
