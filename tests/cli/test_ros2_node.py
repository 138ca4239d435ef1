"""``ros2 node list|info`` against a live reference node (ros2cli 0.32 layouts, ros2node/verb)."""

from __future__ import annotations

import re

import pytest

from .conftest import running_reference
from .helpers import run_ros2


@pytest.fixture(scope='module')
def reference(ros2_exe, cli_env):
    """Run a reference node (real time: no subscription, one publisher of its own)."""
    yield from running_reference(ros2_exe, cli_env, 'offset:=0.1')


def test_node_list_shows_the_reference(ros2_exe, cli_env, reference):
    """The reference is listed; -a adds this command's own hidden node; -c counts."""
    result = run_ros2(ros2_exe, cli_env, 'node', 'list')
    assert (result.returncode, result.stdout, result.stderr) == (0, '/reference\n', '')
    result = run_ros2(ros2_exe, cli_env, 'node', 'list', '-a')
    names = result.stdout.splitlines()
    assert '/reference' in names
    assert any(re.fullmatch(r'/_ros2cli_\d+', n) for n in names), names
    assert names == sorted(names)
    result = run_ros2(ros2_exe, cli_env, 'node', 'list', '-c')
    assert result.stdout == '1\n'


def test_node_info_sections(ros2_exe, cli_env, reference):
    """Info: the node's name, then ros2cli's six sections with its endpoints and their types."""
    result = run_ros2(ros2_exe, cli_env, 'node', 'info', '/reference')
    assert (result.returncode, result.stderr) == (0, '')
    services = ('describe_parameters: rcl_interfaces/srv/DescribeParameters',
                'get_parameter_types: rcl_interfaces/srv/GetParameterTypes',
                'get_parameters: rcl_interfaces/srv/GetParameters',
                'get_type_description: type_description_interfaces/srv/GetTypeDescription',
                'list_parameters: rcl_interfaces/srv/ListParameters',
                'set_parameters: rcl_interfaces/srv/SetParameters',
                'set_parameters_atomically: rcl_interfaces/srv/SetParametersAtomically')
    assert result.stdout == (
        '/reference\n'
        '  Subscribers:\n'
        '\n'
        '  Publishers:\n'
        '    /parameter_events: rcl_interfaces/msg/ParameterEvent\n'
        '    /rosout: rcl_interfaces/msg/Log\n'
        '    /tau_ref: mrfob_interfaces/msg/TorqueReference\n'
        '  Service Servers:\n'
        + ''.join(f'    /reference/{s}\n' for s in services)
        + '  Service Clients:\n'
        '\n'
        '  Action Servers:\n'
        '\n'
        '  Action Clients:\n'
        '\n')
    without_slash = run_ros2(ros2_exe, cli_env, 'node', 'info', 'reference')
    assert (without_slash.returncode, without_slash.stdout) == (0, result.stdout)


def test_node_info_of_a_missing_node(ros2_exe, cli_env):
    """A node not in the graph: "Unable to find node '<name>'" and exit status 1."""
    result = run_ros2(ros2_exe, cli_env, 'node', 'info', '/no_such_node', '--spin-time', '0.5')
    assert (result.returncode, result.stdout, result.stderr) == (
        1, '', "Unable to find node '/no_such_node'\n")
