"""Dead writers: the actuator cuts at once when an input's writer process is gone, not later.

A writer process SIGKILLed is known dead at the next tick (its process is gone); a stopped one
(SIGSTOP: a starved process looks the same) is alive and left to the timeout, and nothing is
marked dead; a writer in the actuator's own process is never dead. Real time, the actuator in
this process, the command writer a small process of the test's (the behaviour on the full loop
is tests/faults/test_failsafe_kills.py).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from mrfob_control.ros.timing import set_stamp, state_qos
from mrfob_control.ros.writers import WriterProcesses
from mrfob_interfaces.msg import ActuatorState, TorqueCommand
from mrfob_sim.actuator_node import ActuatorNode
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

pytestmark = pytest.mark.serial  # real time: a writer process, timeouts of milliseconds
QOS = state_qos('realtime')
# A controller stand-in: 1 N m at 500 Hz, stamped with the wall clock.
_WRITER = """
import time, rclpy
from rclpy.node import Node
from mrfob_interfaces.msg import TorqueCommand
from mrfob_control.ros.timing import publisher_qos, set_stamp
rclpy.init()
node = Node('command_writer')
pub = node.create_publisher(TorqueCommand, 'tau_m_cmd', publisher_qos('realtime'))
msg = TorqueCommand(tau_m=1.0)
while True:
    set_stamp(msg.header.stamp, time.time_ns())
    pub.publish(msg)
    time.sleep(0.002)
"""


@pytest.fixture
def writer():
    """Start a command writer process (killed at the end); yield its Popen."""
    proc = subprocess.Popen([sys.executable, '-c', _WRITER], env=os.environ)
    try:
        yield proc
    finally:
        proc.kill()
        proc.wait()


def _actuator(ros, **params):
    node = ros.add(ActuatorNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=500.0), *(Parameter(k, value=v) for k, v in params.items())]))
    return node, ros.probe('actuator_state', ActuatorState, QOS, name='state_probe')


def _applying(ros, states, timeout=30.0) -> bool:
    return ros.spin_until(lambda: sum(m.tau_m == 1.0 for _, m in states[-20:]) >= 10, timeout)


def test_a_killed_writer_is_known_dead_at_the_next_tick(ros, writer):
    """SIGKILL: dead mark and 0 N m within 50 ms, though command_timeout is 5 s."""
    act, states = _actuator(ros, command_timeout=5.0)
    assert _applying(ros, states), 'no command applied'
    # The watch learns the writer's process from the graph (refreshed every 0.25 s).
    assert ros.spin_until(lambda: act._cmd_writers.local, timeout=5.0)
    t_kill = time.monotonic()
    writer.send_signal(signal.SIGKILL)  # not reaped yet: a zombie is dead too
    assert ros.spin_until(lambda: act.cmd_dead_ns is not None, timeout=2.0)
    assert ros.spin_until(lambda: states[-1][1].command_timeout, timeout=2.0)
    first = next(t for t, m in states if t > t_kill and m.command_timeout)
    print(f'\nwriter SIGKILLed: 0 N m after {(first - t_kill) * 1e3:.1f} ms (command_timeout 5 s)')
    assert first - t_kill < 0.05 + 0.2  # 50 ms, and scheduling slack on a loaded machine
    assert act.writer_deaths == 1
    assert all(m.tau_m == 0.0 for t, m in states if t > first + 0.01)
    writer.wait()


def test_a_stopped_writer_is_alive_and_left_to_the_timeout(ros, writer):
    """SIGSTOP: no dead mark; the 30 ms timeout cuts; SIGCONT: the command applies again."""
    act, states = _actuator(ros, command_timeout=0.03)
    assert _applying(ros, states)
    assert ros.spin_until(lambda: act._cmd_writers.local, timeout=5.0)
    writer.send_signal(signal.SIGSTOP)
    try:
        assert ros.spin_until(lambda: states[-1][1].command_timeout, timeout=5.0)
        ros.spin_for(0.6)  # two refreshes of the watch, the process still there
        assert act.cmd_dead_ns is None and act.writer_deaths == 0
    finally:
        writer.send_signal(signal.SIGCONT)
    del states[:]
    assert _applying(ros, states, timeout=10.0)


def test_a_writer_in_this_process_is_never_dead(ros):
    """The watch of a topic written by this process: alive whatever; unknown until learnt."""
    node = ros.add(Node('local_writer', context=ros.context))
    node.create_publisher(TorqueCommand, 'tau_m_cmd', QOS)
    reader = ros.add(Node('local_reader', context=ros.context))
    reader.create_subscription(TorqueCommand, 'tau_m_cmd', lambda _m: None, QOS)
    watch = WriterProcesses(reader, 'tau_m_cmd', refresh=0.0)
    assert not watch.all_dead()  # nothing known yet: no evidence
    assert ros.spin_until(lambda: (watch.refresh(), bool(watch.local))[1], timeout=5.0)
    assert [pid for pid, _ in watch.local.values()] == [os.getpid()]
    assert not watch.all_dead()


def test_a_command_queued_before_the_death_neither_applies_nor_revives(ros):
    """A command stamped before the writer was known dead is dropped; a later one revives.

    Realtime: the queued one (taken after the death) would undo the cut.
    """
    actuator = ros.add(ActuatorNode(context=ros.context,
                                    parameter_overrides=[Parameter('rate_hz', value=100.0)]))
    dead_ns = actuator.get_clock().now().nanoseconds
    actuator.cmd_dead_ns = dead_ns
    held = list(actuator.driver.cmd_values)
    queued = TorqueCommand(tau_m=3.0)
    set_stamp(queued.header.stamp, dead_ns - 5_000_000)
    actuator._on_command_realtime(queued)
    assert actuator.cmd_dead_ns == dead_ns and list(actuator.driver.cmd_values) == held
    fresh = TorqueCommand(tau_m=2.0)
    set_stamp(fresh.header.stamp, dead_ns + 1)
    actuator._on_command_realtime(fresh)
    assert actuator.cmd_dead_ns is None and list(actuator.driver.cmd_values) == [2.0]
