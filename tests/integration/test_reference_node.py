"""The reference node publishes the profile its parameters describe and rejects bad ones."""

from __future__ import annotations

import itertools

from mrfob_control.core.reference import evaluate, ReferenceProfile
from mrfob_control.reference_node import ReferenceNode
from mrfob_interfaces.msg import TorqueReference
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_sensor_data


def _start(ros, **overrides):
    params = [Parameter(name, value=value) for name, value in overrides.items()]
    node = ros.add(ReferenceNode(context=ros.context, parameter_overrides=params))
    probe = ros.add(Node('probe', context=ros.context))
    received = []
    probe.create_subscription(TorqueReference, 'tau_ref', received.append,
                              qos_profile_sensor_data)
    return node, probe, received


def test_published_values_follow_the_sine_profile(ros):
    """Each published tau_ref equals the closed-form sine at the stamp's time since t0."""
    node, _, received = _start(ros, profile='sine', offset=0.2, amplitude=0.5, frequency=2.0,
                               rate_hz=200.0)
    assert ros.spin_until(lambda: len(received) >= 20)
    profile = ReferenceProfile(kind='sine', offset=0.2, amplitude=0.5, frequency=2.0)
    t0 = node._t0.nanoseconds
    for msg in received:
        t = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec - t0) * 1e-9
        assert msg.tau_ref == pytest.approx(evaluate(profile, t), abs=1e-12)
    values = [m.tau_ref for m in received]
    assert max(values) - min(values) > 0.1  # the sine moves within 20 ticks at 2 Hz / 200 Hz


def test_parameter_service_rejects_invalid_values_and_keeps_previous(ros):
    """Out-of-range and unknown-kind sets fail with their reason; a valid set takes effect."""
    _, probe, received = _start(ros, profile='constant', offset=0.3)
    client = AsyncParameterClient(probe, 'reference')
    assert ros.spin_until(lambda: client.services_are_ready(), timeout=10.0)
    future = client.set_parameters([
        Parameter('frequency', value=-1.0),
        Parameter('profile', value='triangle'),
        Parameter('offset', value=1.25),
    ])
    assert ros.spin_until(future.done)
    results = future.result().results
    assert not results[0].successful and 'frequency' in results[0].reason
    assert 'Min: 0.0' in results[0].reason
    assert not results[1].successful and "profile 'triangle'" in results[1].reason
    assert results[2].successful
    received.clear()
    assert ros.spin_until(lambda: len(received) >= 3)
    assert all(m.tau_ref == pytest.approx(1.25) for m in received)


@pytest.mark.serial  # a rate over 3 s of wall time: a starved worker misses whole periods
def test_heartbeat_keeps_its_rate_when_every_callback_runs_late(ros):
    """Callbacks 0-15 ms late (a busy executor) still come every HEARTBEAT on average.

    The timer counts from when each tick was due: reset from the callback instead, the
    lateness added to every period (this test saw 15.5 Hz for the 20 Hz heartbeat so).
    """
    import time

    from mrfob_control.reference_node import HEARTBEAT

    _, _, received = _start(ros, profile='constant', offset=0.3)
    assert ros.spin_until(lambda: len(received) >= 1)
    received.clear()
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        ros.executor.spin_once(timeout_sec=0.001)
        time.sleep(0.015)  # the executor is busy elsewhere: the next tick is taken late
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in received]
    # A tick taken more than a period late is skipped (rcl's timer keeps to its grid): a
    # stall of this test process (a loaded CI machine) costs whole ticks, which is not what
    # is tested here, so those gaps are left out and must stay few. Reset from the callback,
    # every period would be longer by the lateness: 57.5 ms on average here.
    periods = [b - a for a, b in itertools.pairwise(stamps)]
    kept = [p for p in periods if p < 1.5 * HEARTBEAT]
    assert len(kept) >= 0.9 * len(periods), periods
    assert sum(kept) / len(kept) == pytest.approx(HEARTBEAT, rel=0.02), (periods, len(stamps))
