"""The realtime links' DDS liveliness: the writers offer the lease the actuator requests.

The behaviour it buys (a SIGKILLed controller or environment cut within the lease) is
tests/faults/test_failsafe_kills.py; here the QoS each node puts on the graph, as
``ros2 topic info -v`` would show it.
"""

from __future__ import annotations

from mrfob_control.controller_node import ControllerNode
from mrfob_control.schema import LIVELINESS_LEASE
from mrfob_sim.actuator_node import ActuatorNode
from mrfob_sim.environment_node import EnvironmentNode
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import LivelinessPolicy

pytestmark = pytest.mark.serial  # DDS liveliness leases in real time

TOPICS = ('tau_m_cmd', 'environment_state')


def _leases(infos) -> list[tuple[LivelinessPolicy, float]]:
    return [(i.qos_profile.liveliness, i.qos_profile.liveliness_lease_duration.nanoseconds * 1e-9)
            for i in infos]


def _graph(ros, lease: float | None):
    extra = [] if lease is None else [Parameter('liveliness_lease', value=lease)]
    for cls in (ActuatorNode, ControllerNode, EnvironmentNode):
        ros.add(cls(context=ros.context,
                    parameter_overrides=[Parameter('rate_hz', value=100.0), *extra]))
    graph = ros.add(Node('graph', context=ros.context))
    assert ros.spin_until(lambda: all(
        graph.count_publishers(t) >= 1 and graph.count_subscribers(t) >= 1 for t in TOPICS),
        timeout=20.0)
    return {t: (_leases(graph.get_publishers_info_by_topic(t)),
                _leases(i for i in graph.get_subscriptions_info_by_topic(t)
                        if i.node_name == 'actuator')) for t in TOPICS}


def test_realtime_writers_offer_the_lease_the_actuator_requests(ros):
    """Controller and environment offer LIVELINESS_LEASE; the actuator requests it."""
    for topic, (offered, requested) in _graph(ros, None).items():
        for kind, lease in offered + requested:
            assert kind == LivelinessPolicy.AUTOMATIC, topic
            # DDS carries durations in 2^-32 s: equal to 1 us.
            assert lease == pytest.approx(LIVELINESS_LEASE, abs=1e-6), topic
        assert len(offered) == 1 and len(requested) == 1, topic


def test_a_zero_lease_leaves_the_default_liveliness(ros):
    """liveliness_lease 0: no lease on either side (any writer matches the actuator)."""
    for topic, (offered, requested) in _graph(ros, 0.0).items():
        assert len(offered) == 1 and len(requested) == 1, topic
        for _kind, lease in offered + requested:
            assert lease > 1e6, topic  # infinite, as DDS reports it


def test_a_command_queued_before_the_loss_neither_applies_nor_revives(ros):
    """A command stamped before the writer was known dead is dropped; a later one revives.

    Realtime: the queued one (taken after the loss) would undo the cut.
    """
    from mrfob_control.ros.timing import set_stamp
    from mrfob_interfaces.msg import TorqueCommand

    actuator = ros.add(ActuatorNode(context=ros.context,
                                    parameter_overrides=[Parameter('rate_hz', value=100.0)]))
    dead_ns = actuator.get_clock().now().nanoseconds
    actuator._cmd_dead_ns = dead_ns
    held = actuator._cmd_in.value
    queued = TorqueCommand(tau_m=3.0)
    set_stamp(queued.header.stamp, dead_ns - 5_000_000)
    actuator._on_command_realtime(queued)
    assert actuator._cmd_dead_ns == dead_ns and actuator._cmd_in.value == held
    fresh = TorqueCommand(tau_m=2.0)
    set_stamp(fresh.header.stamp, dead_ns + 1)
    actuator._on_command_realtime(fresh)
    assert actuator._cmd_dead_ns is None and actuator._cmd_in.value == (2.0,)
