"""One ``ros2 param set`` is one change: one SetParameters request, one ParameterEvent.

A set that was sent again after 1 s without an answer made four ParameterEvents of one
``ros2 param set /controller J_r 0.2`` beside other work (issue 27). The value now goes out
in exactly one request, after an empty SetParameters request has shown that the service's
answers reach the command; only that check is sent again.
"""

from __future__ import annotations

import pytest

from .conftest import running_reference
from .helpers import NODE_TIMEOUT, run_beside

@pytest.fixture(scope='module')
def reference(ros2_exe, cli_env):
    """Run a reference node (its amplitude is what the tests set)."""
    yield from running_reference(ros2_exe, cli_env, 'amplitude:=1.0')


@pytest.fixture(params=[0, 2], ids=['idle', 'two-hogs'])
def hogs(request) -> int:
    """Return how many processes keep a core busy each while the command runs."""
    return request.param


def _events(ros, publisher: str) -> list:
    """Subscribe /parameter_events (reliable, deep); the list fills with the events.

    Returns once the subscription has matched ``publisher``'s writer: this test's
    participant is new and may need a few seconds to discover it (ros2_pip.view).
    """
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    node = ros.add(Node('parameter_event_probe', context=ros.context))
    events = []
    subscription = node.create_subscription(
        ParameterEvent, '/parameter_events', lambda e: events.append(e),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))

    def matched() -> bool:
        writers = node.get_publishers_info_by_topic('/parameter_events')
        return any(w.node_name == publisher for w in writers) and \
            subscription.get_publisher_count() >= len(writers)

    assert ros.spin_until(matched, timeout=30.0), f"never matched {publisher}'s writer"
    ros.spin_for(0.2)
    return events


@pytest.mark.parametrize('mode', [(), ('--no-daemon',)], ids=['daemon', 'no-daemon'])
def test_one_set_gives_one_parameter_event(ros, ros2_exe, cli_env, reference, hogs, mode):
    """Amplitude set to a new value once: exactly one event of /reference changes it.

    The hogs run from the command's start to its end; the events are counted for 3 s more
    (a resend came 1 s apart).
    """
    from mrfob_tools.processes import CpuHogs

    events = _events(ros, 'reference')
    value = 1.25 + 0.25 * hogs + 0.125 * len(mode)  # a value no other case sets
    with CpuHogs(hogs, seconds=120.0):
        rc, out, err = run_beside(ros, ros2_exe, cli_env, 'param', 'set', '/reference',
                                  'amplitude', str(value), '--timeout', NODE_TIMEOUT, *mode,
                                  timeout=60.0)
    assert (rc, out, err) == (0, 'Set parameter successful\n', '')
    ros.spin_for(3.0)
    changes = [p.value.double_value for e in events if e.node == '/reference'
               for p in e.changed_parameters if p.name == 'amplitude']
    assert changes == [value]


def _set_server(ros, answered) -> list:
    """Start /lossy_set, whose set_parameters answers a request only if ``answered(n, req)``.

    Return the list of requests it received, each as its parameter names. An unanswered
    request is an async callback awaiting a future that never completes, as when a response
    is lost on the way.
    """
    from rcl_interfaces.msg import SetParametersResult
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.node import Node
    from rclpy.task import Future

    node = ros.add(Node('lossy_set', context=ros.context, start_parameter_services=False))
    requests = []

    async def set_parameters(request, response):
        requests.append([p.name for p in request.parameters])
        if not answered(len(requests), request):
            await Future()
        response.results = [SetParametersResult(successful=True) for _ in request.parameters]
        return response

    node.create_service(GetParameters, 'lossy_set/get_parameters', lambda _req, resp: resp)
    node.create_service(SetParameters, 'lossy_set/set_parameters', set_parameters,
                        callback_group=ReentrantCallbackGroup())
    return requests


@pytest.mark.parametrize('mode', [(), ('--no-daemon',)], ids=['daemon', 'no-daemon'])
def test_a_lost_check_is_sent_again_and_the_value_once(ros, ros2_exe, cli_env, mode):
    """The first (empty) request goes unanswered: the check again after 1 s, then the value."""
    requests = _set_server(ros, lambda n, _request: n > 1)
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'param', 'set', '/lossy_set', 'x', '1.5',
                              '--timeout', NODE_TIMEOUT, *mode)
    assert (rc, out, err) == (0, 'Set parameter successful\n', '')
    assert requests == [[], [], ['x']]


def test_an_unanswered_set_is_not_sent_again(ros, ros2_exe, cli_env):
    """The check is answered, the value never: one request with it, an error after 10 s."""
    requests = _set_server(ros, lambda _n, request: not request.parameters)
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'param', 'set', '/lossy_set', 'x', '1.5',
                              '--timeout', NODE_TIMEOUT)
    assert (rc, out) == (1, '')
    assert err == ('No answer from the parameter services of node /lossy_set within 10 s; '
                   'the change may have been applied\n')
    assert requests == [[], ['x']]


def test_a_never_answered_check_sends_no_value(ros, ros2_exe, cli_env):
    """No answer at all: only checks go out (one a second), the value never; error after 10 s."""
    requests = _set_server(ros, lambda _n, _request: False)
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'param', 'set', '/lossy_set', 'x', '1.5',
                              '--timeout', NODE_TIMEOUT)
    assert (rc, out) == (1, '')
    assert err == 'No answer from the parameter services of node /lossy_set within 10 s\n'
    assert 9 <= len(requests) <= 10 and all(r == [] for r in requests)
