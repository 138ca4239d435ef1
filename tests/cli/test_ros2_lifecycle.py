"""``ros2 lifecycle nodes|get|list|set`` against a live controller (ros2cli 0.32, ros2lifecycle).

The controller is an rclpy LifecycleNode; with ``autostart:=false`` it waits unconfigured.
Expected transitions are rcl_lifecycle's default state machine as ros2cli's own test prints
it (``ros2lifecycle/test/test_cli.py``, ``ALL_LIFECYCLE_NODE_TRANSITIONS``).
"""

from __future__ import annotations

import pytest

from .conftest import running_node
from .helpers import NODE_TIMEOUT, run_beside, run_ros2

# rcl_lifecycle's transition graph, in its order: (label, id, start state, goal state).
GRAPH = (
    ('configure', 1, 'unconfigured', 'configuring'),
    ('transition_success', 10, 'configuring', 'inactive'),
    ('transition_failure', 11, 'configuring', 'unconfigured'),
    ('transition_error', 12, 'configuring', 'errorprocessing'),
    ('cleanup', 2, 'inactive', 'cleaningup'),
    ('transition_success', 20, 'cleaningup', 'unconfigured'),
    ('transition_failure', 21, 'cleaningup', 'inactive'),
    ('transition_error', 22, 'cleaningup', 'errorprocessing'),
    ('activate', 3, 'inactive', 'activating'),
    ('transition_success', 30, 'activating', 'active'),
    ('transition_failure', 31, 'activating', 'inactive'),
    ('transition_error', 32, 'activating', 'errorprocessing'),
    ('deactivate', 4, 'active', 'deactivating'),
    ('transition_success', 40, 'deactivating', 'inactive'),
    ('transition_failure', 41, 'deactivating', 'active'),
    ('transition_error', 42, 'deactivating', 'errorprocessing'),
    ('shutdown', 5, 'unconfigured', 'shuttingdown'),
    ('shutdown', 6, 'inactive', 'shuttingdown'),
    ('shutdown', 7, 'active', 'shuttingdown'),
    ('transition_success', 50, 'shuttingdown', 'finalized'),
    ('transition_failure', 51, 'shuttingdown', 'finalized'),
    ('transition_error', 52, 'shuttingdown', 'errorprocessing'),
    ('transition_success', 60, 'errorprocessing', 'unconfigured'),
    ('transition_failure', 61, 'errorprocessing', 'finalized'),
    ('transition_error', 62, 'errorprocessing', 'finalized'),
)
# The primary states a node can rest in, ``get``'s ``<label> [<id>]``.
UNCONFIGURED, INACTIVE, ACTIVE = 'unconfigured [1]\n', 'inactive [2]\n', 'active [3]\n'


def _listing(start: str | None = None) -> str:
    """ros2cli's ``list`` output: the transitions from ``start`` (None: all of them)."""
    return ''.join(f'- {label} [{i}]\n\tStart: {a}\n\tGoal: {b}\n'
                   for label, i, a, b in GRAPH if start in (None, a))


def _offered(start: str) -> str:
    """Return set's ``- <label> [<id>]`` lines of the transitions available from ``start``."""
    return ''.join(f'- {label} [{i}]\n' for label, i, a, _ in GRAPH if a == start)


def _lifecycle(ros2_exe, env, *args, spin_time: str | None = NODE_TIMEOUT):
    """Run ``ros2 lifecycle <args> [--spin-time <spin_time>]``; (status, stdout, stderr).

    A verb about one node stops waiting as soon as it sees the node, so the generous default
    costs nothing when the node is there; None keeps the command's default (lists).
    """
    spin = () if spin_time is None else ('--spin-time', spin_time)
    result = run_ros2(ros2_exe, env, 'lifecycle', *args, *spin)
    return result.returncode, result.stdout, result.stderr


@pytest.fixture(scope='module')
def controller(ros2_exe, cli_env):
    """Run an unconfigured controller (autostart false) at 100 Hz, named /controller."""
    yield from running_node(ros2_exe, cli_env, 'controller', 'controller', 'autostart',
                            '-p', 'autostart:=false', '-p', 'rate_hz:=100.0')


def test_nodes_lists_the_controller(ros2_exe, cli_env, controller):
    """The controller is the one lifecycle node; -a adds none; -c counts it.

    This command's own hidden node has no lifecycle services, so -a lists no more.
    """
    assert _lifecycle(ros2_exe, cli_env, 'nodes', spin_time=None) == (0, '/controller\n', '')
    assert _lifecycle(ros2_exe, cli_env, 'nodes', '-a', spin_time=None) == (
        0, '/controller\n', '')
    assert _lifecycle(ros2_exe, cli_env, 'nodes', '--count-nodes', spin_time=None) == (
        0, '1\n', '')


def test_list_all_prints_the_transition_graph(ros2_exe, cli_env, controller):
    """-a prints rcl_lifecycle's whole transition graph in ros2cli's three-line format."""
    assert _lifecycle(ros2_exe, cli_env, 'list', '/controller', '-a') == (0, _listing(), '')


@pytest.mark.serial  # each transition answered within 10 s, also on a busy machine
def test_configure_activate_deactivate(ros2_exe, cli_env, controller):
    """configure, activate by label and deactivate by id 4, each successful; get follows.

    From active, list offers deactivate and shutdown, and set of configure is refused with
    ros2cli's list of those two (exit status 1, state unchanged).
    """
    assert _lifecycle(ros2_exe, cli_env, 'get', '/controller') == (0, UNCONFIGURED, '')
    assert _lifecycle(ros2_exe, cli_env, 'list', 'controller') == (
        0, _listing('unconfigured'), '')
    assert _lifecycle(ros2_exe, cli_env, 'set', '/controller', 'configure') == (
        0, 'Transitioning successful\n', '')
    assert _lifecycle(ros2_exe, cli_env, 'get', 'controller') == (0, INACTIVE, '')
    assert _lifecycle(ros2_exe, cli_env, 'set', '/controller', 'activate') == (
        0, 'Transitioning successful\n', '')
    assert _lifecycle(ros2_exe, cli_env, 'get', '/controller') == (0, ACTIVE, '')
    # get without a node: every lifecycle node, prefixed with its name
    assert _lifecycle(ros2_exe, cli_env, 'get', spin_time=None) == (
        0, f'/controller: {ACTIVE}', '')

    assert _lifecycle(ros2_exe, cli_env, 'list', '/controller') == (0, _listing('active'), '')
    assert _listing('active') == (
        '- deactivate [4]\n\tStart: active\n\tGoal: deactivating\n'
        '- shutdown [7]\n\tStart: active\n\tGoal: shuttingdown\n')
    assert _lifecycle(ros2_exe, cli_env, 'set', '/controller', 'configure') == (
        1, '', 'Unknown transition requested, available ones are:\n' + _offered('active'))
    assert _lifecycle(ros2_exe, cli_env, 'get', '/controller') == (0, ACTIVE, '')

    assert _lifecycle(ros2_exe, cli_env, 'set', '/controller', '4') == (
        0, 'Transitioning successful\n', '')
    assert _lifecycle(ros2_exe, cli_env, 'get', '/controller') == (0, INACTIVE, '')


@pytest.mark.parametrize('args', [
    ('get', '/no_such_node'),
    ('list', 'no_such_node'),
    ('set', '/no_such_node', 'configure'),
])
def test_a_missing_node(ros2_exe, cli_env, args):
    """A node not in the graph: ros2cli's 'Node not found' on stderr, exit status 1."""
    assert _lifecycle(ros2_exe, cli_env, *args, spin_time='0.5') == (1, '', 'Node not found\n')


def test_a_refused_configure(ros2_exe, cli_env):
    """A J_r that breaks passivity: 'Transitioning failed', exit status 1, still unconfigured.

    J_r = 0.1 kg m^2 < J_m = 0.14 breaks Lemma 1; the start-up values are taken without the
    passivity check when autostart is false, and configure refuses them (ros2cli would exit
    with status 0 after the same message).
    """
    node = running_node(ros2_exe, cli_env, 'controller', 'refusing_controller', 'autostart',
                        '-r', '__node:=refusing_controller', '-p', 'autostart:=false',
                        '-p', 'rate_hz:=100.0', '-p', 'mode:=mrfob', '-p', 'J_r:=0.1')
    next(node)
    try:
        assert _lifecycle(ros2_exe, cli_env, 'set', '/refusing_controller', 'configure') == (
            1, '', 'Transitioning failed\n')
        assert _lifecycle(ros2_exe, cli_env, 'get', '/refusing_controller') == (
            0, UNCONFIGURED, '')
    finally:
        node.close()


def test_a_hidden_node(ros2_exe, cli_env):
    """A hidden name ('_' prefix) is found only with --include-hidden-nodes, as in ros2cli."""
    node = running_node(ros2_exe, cli_env, 'controller', '_hidden_controller', 'autostart',
                        '-r', '__node:=_hidden_controller', '-p', 'autostart:=false',
                        '-p', 'rate_hz:=100.0')
    next(node)
    try:
        assert _lifecycle(ros2_exe, cli_env, 'get', '/_hidden_controller') == (
            1, '', 'Node not found\n')
        assert _lifecycle(ros2_exe, cli_env, 'get', '--include-hidden-nodes',
                          '/_hidden_controller') == (0, UNCONFIGURED, '')
    finally:
        node.close()


def _mute_change_state_server(ros) -> list:
    """Start a lifecycle node /mute_lifecycle, unconfigured, that never answers change_state.

    get_state and get_available_transitions answer (configure is available); return the list
    of change_state requests it received. An unanswered request is an async callback awaiting
    a future that never completes.
    """
    from lifecycle_msgs.msg import State, Transition, TransitionDescription
    from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.node import Node
    from rclpy.task import Future

    node = ros.add(Node('mute_lifecycle', context=ros.context))
    unconfigured = State(id=State.PRIMARY_STATE_UNCONFIGURED, label='unconfigured')
    configure = TransitionDescription(
        transition=Transition(id=Transition.TRANSITION_CONFIGURE, label='configure'),
        start_state=unconfigured,
        goal_state=State(id=State.TRANSITION_STATE_CONFIGURING, label='configuring'))
    requests = []

    def get_state(_request, response):
        response.current_state = unconfigured
        return response

    def get_available_transitions(_request, response):
        response.available_transitions = [configure]
        return response

    async def change_state(request, response):
        requests.append(request.transition.label)
        await Future()  # never done: this request is never answered
        return response

    node.create_service(GetState, 'mute_lifecycle/get_state', get_state)
    node.create_service(GetAvailableTransitions, 'mute_lifecycle/get_available_transitions',
                        get_available_transitions)
    node.create_service(ChangeState, 'mute_lifecycle/change_state', change_state,
                        callback_group=ReentrantCallbackGroup())
    return requests


def test_set_sends_change_state_once(ros, ros2_exe, cli_env):
    """An unanswered change_state is never sent again (a second configure could act twice).

    After 10 s the command gives up as ros2cli reports a failed call, with exit status 1.
    """
    requests = _mute_change_state_server(ros)
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'lifecycle', 'set', '/mute_lifecycle',
                              'configure', '--spin-time', NODE_TIMEOUT)
    assert (rc, out, err) == (
        1, '', "Exception while calling service of node '/mute_lifecycle': No answer from "
               'service /mute_lifecycle/change_state within 10 s\n')
    assert requests == ['configure']
