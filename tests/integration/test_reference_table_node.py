"""The reference node plays a table profile given as (read-only) array parameters."""

from __future__ import annotations

from mrfob_control.core.reference import evaluate, ReferenceProfile
from mrfob_control.reference_node import ReferenceNode
from mrfob_interfaces.msg import TorqueReference
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

T = (0.0, 0.05, 0.10, 0.20)
TAU = (0.0, 1.0, 1.0, -1.0)


def test_published_values_follow_the_table(ros):
    """Each tau_ref equals the interpolated table at the stamp's time since the first tick."""
    node = ros.add(ReferenceNode(context=ros.context, parameter_overrides=[
        Parameter('profile', value='table'), Parameter('rate_hz', value=200.0),
        Parameter('table_t', value=list(T)), Parameter('table_tau_ref', value=list(TAU))]))
    received = ros.probe('tau_ref', TorqueReference, qos_profile_sensor_data)
    assert ros.spin_until(lambda: len(received) >= 70, timeout=20.0)  # 0.35 s: past the end
    profile = ReferenceProfile(kind='table', table_t=T, table_tau_ref=TAU)
    t0 = node._t0.nanoseconds
    values = []
    for _, msg in received:
        t = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec - t0) * 1e-9
        assert abs(msg.tau_ref - evaluate(profile, t)) < 1e-12
        values.append(msg.tau_ref)
    assert max(values) == 1.0 and min(values) == -1.0  # the hold, then the end value


def test_table_points_are_read_only_and_a_bad_table_stops_the_node(ros):
    """Setting table_t is refused as read-only; unequal lengths refuse to start, naming them."""
    node = ros.add(ReferenceNode(context=ros.context, parameter_overrides=[
        Parameter('table_t', value=[0.0, 1.0]), Parameter('table_tau_ref', value=[0.0, 1.0])]))
    result = node.set_parameters([Parameter('table_t', value=[0.0, 2.0])])[0]
    assert not result.successful and 'read-only' in result.reason
    try:
        ReferenceNode(context=ros.context, parameter_overrides=[
            Parameter('profile', value='table'), Parameter('table_t', value=[0.0, 1.0]),
            Parameter('table_tau_ref', value=[0.0])])
    except ValueError as exc:
        assert 'table_tau_ref has 1' in str(exc)
    else:
        raise AssertionError('a table with unequal lengths was accepted')
