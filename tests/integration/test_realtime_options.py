"""Real-time options: controller ``trigger``, ``state_stamp``, ``loop_latency``, scheduling.

The controller's ``trigger``, the command's ``state_stamp``, the actuator's in-band
``loop_latency``, and every node's ``sched_priority`` / ``cpu_affinity``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

from mrfob_control.controller_node import ControllerNode
from mrfob_interfaces.msg import ActuatorState, ControllerState, TorqueCommand
from mrfob_sim.actuator_node import ActuatorNode
from mrfob_control.ros.timing import ns_from_stamp, stamp_from_ns, state_qos
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
import pytest

pytestmark = pytest.mark.serial  # ticks per state and loop latency in real time

QOS = state_qos('realtime')
# The probes' own readers: best effort to match the publishers, but a deep history, so that a
# sample is not overwritten before this single executor takes it.
PROBE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)


def _feeder(ros):
    """Add a node publishing hand-made actuator states, recording commands and outputs."""
    node = ros.add(Node('feeder', context=ros.context))
    pub = node.create_publisher(ActuatorState, 'actuator_state', QOS)
    cmds, outs = [], []
    node.create_subscription(TorqueCommand, 'tau_m_cmd', cmds.append, PROBE_QOS)
    node.create_subscription(ControllerState, 'controller_state', outs.append, PROBE_QOS)
    return node, pub, cmds, outs


def _state(stamp_ns: int, tau_e: float) -> ActuatorState:
    msg = ActuatorState()
    msg.header.stamp = stamp_from_ns(stamp_ns)
    msg.tau_e, msg.theta, msg.theta_dot = tau_e, 0.001 * tau_e, 0.0
    return msg


def _connected(ros, node, pub) -> None:
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1
                          and node.count_publishers('tau_m_cmd') >= 1, timeout=20.0)


def test_trigger_state_ticks_once_per_state_and_the_timer_only_flags_silence(ros):
    """Each state gives one tick answering it (state_stamp = its stamp); silence: stale ticks."""
    # omega_q 50 rad/s: the default 125.7 rad/s makes the 50 Hz loop diverge (J_r omega_q T =
    # 0.39 kg m^2 > 2 J_m), which the controller refuses (20 rad/s leaves the PD unstable).
    controller = ros.add(ControllerNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=50.0), Parameter('trigger', value='state'),
        Parameter('stale_periods', value=2), Parameter('omega_q', value=50.0)]))
    node, pub, cmds, outs = _feeder(ros)
    _connected(ros, node, pub)
    # Best effort: resend a first state until it is answered (the match may still be settling).
    warm = time.time_ns()
    for _ in range(50):
        pub.publish(_state(warm, 0.0))
        if ros.spin_until(lambda: any(not o.stale_input for o in outs), timeout=0.1):
            break
    ros.spin_for(0.05)
    cmds.clear()
    outs.clear()
    t0 = time.time_ns()
    stamps = [t0 + i * 1_000_000 for i in range(20)]  # 1 ms apart: 20 x the 50 Hz timer rate
    for i, stamp in enumerate(stamps):
        pub.publish(_state(stamp, 0.01 * i))
        ros.spin_until(lambda n=i: sum(not o.stale_input for o in outs) > n, timeout=2.0)
    fresh = [c for c in cmds if ns_from_stamp(c.state_stamp)]
    assert [ns_from_stamp(c.state_stamp) for c in fresh] == stamps
    assert [o.tau_e for o in outs if not o.stale_input] == [0.01 * i for i in range(20)]
    ticks = [o.tick for o in outs]
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))
    # No more states: the watchdog timer (50 Hz, stale after 2 periods = 40 ms) commands 0 N m.
    quiet = len(outs)
    assert ros.spin_until(lambda: any(o.stale_input for o in outs[quiet:]), timeout=2.0)
    stale = [c for c in cmds[len(fresh):] if not ns_from_stamp(c.state_stamp)]
    assert stale and all(c.tau_m == 0.0 for c in stale)
    assert controller.trigger == 'state'


def test_trigger_timer_commands_name_the_state_they_used(ros):
    """Timer ticks at 500 Hz with states at ~50 Hz: every command names the newest state."""
    ros.add(ControllerNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=500.0), Parameter('stale_periods', value=50)]))
    node, pub, cmds, outs = _feeder(ros)
    _connected(ros, node, pub)
    sent = []

    def send():
        stamp = time.time_ns()
        sent.append(stamp)
        pub.publish(_state(stamp, 0.1))

    def named() -> list[int]:  # the state stamps the commands name
        return [ns_from_stamp(c.state_stamp) for c in cmds if ns_from_stamp(c.state_stamp)]

    timer = node.create_timer(0.02, send)
    # At least 10 states, and on until the ticks outnumber them (within 10 s): a stall of this
    # process costs ticks and states alike, and over 0.2 s one left 14 ticks for 8 states.
    assert ros.spin_until(lambda: len(sent) >= 10 and len(named()) > 3 * len(sent),
                          timeout=10.0), (len(sent), len(named()))
    timer.cancel()
    used = named()
    assert len(used) > 2 * len(set(used))  # timer ticks reuse the held state (ZOH)
    assert set(used) <= set(sent)
    assert used == sorted(used)


def test_actuator_reports_the_loop_latency_in_band(ros):
    """Actuator + controller (500 Hz): loop_latency = command arrival - its state's stamp."""
    ros.add(ActuatorNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=500.0), Parameter('command_timeout', value=0.1)]))
    ros.add(ControllerNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=500.0), Parameter('trigger', value='state'),
        Parameter('stale_periods', value=50)]))
    states = ros.probe('actuator_state', ActuatorState, PROBE_QOS, name='latency_probe')
    cmds = ros.probe('tau_m_cmd', TorqueCommand, PROBE_QOS, name='cmd_probe')
    assert ros.spin_until(lambda: sum(math.isfinite(m.loop_latency) for _, m in states) >= 50,
                          timeout=20.0)
    lat = [m.loop_latency for _, m in states if math.isfinite(m.loop_latency)]
    assert all(0.0 < x < 0.5 for x in lat), (min(lat), max(lat))
    # The commands name states the actuator did publish. Only states from the probe's first
    # one on can be checked (the command probe may match before the state probe does; 9 of
    # 66 commands once failed this check in CI); best effort may still drop a few later ones.
    stamps = {ns_from_stamp(m.header.stamp) for _, m in states}
    named = [s for s in (ns_from_stamp(c.state_stamp) for _, c in cmds) if s >= min(stamps)]
    assert named and sum(s in stamps for s in named) >= 0.9 * len(named)


def test_nodes_apply_sched_priority_and_cpu_affinity_to_their_process():
    """A controller started with sched_priority 2, cpu_affinity [cpu]: all threads FIFO 2."""
    cpu = min(os.sched_getaffinity(0))
    code = f"""
import json, os, rclpy
from rclpy.parameter import Parameter
from mrfob_control.controller_node import ControllerNode
rclpy.init()
node = ControllerNode(parameter_overrides=[Parameter('sched_priority', value=2),
                                           Parameter('cpu_affinity', value='{cpu}')])
tids = [int(t) for t in os.listdir('/proc/self/task')]
print(json.dumps([(os.sched_getscheduler(t), os.sched_getparam(t).sched_priority,
                   sorted(os.sched_getaffinity(t))) for t in tids]))
node.destroy_node()
rclpy.shutdown()
"""
    # Discovery off: no peers. Once in a full run the child hung for 120 s after
    # destroy_node, all 16 threads FIFO 2 on one CPU; under the suite's LOCALHOST range Fast
    # DDS shares memory segments with the other processes of the domain, whose locks a
    # normal-priority holder on that CPU may never get to release (likely, not traced).
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'}
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=120, env=env)
    assert result.returncode == 0, result.stderr
    threads = json.loads(result.stdout.strip().splitlines()[-1])
    assert len(threads) > 3  # the DDS threads too, not only the one calling
    assert all(t == [os.SCHED_FIFO, 2, [cpu]] for t in threads), threads
    assert 'scheduling: SCHED_FIFO priority 2' in result.stderr


def test_out_of_range_sched_priority_stops_the_node_with_the_name():
    """An out-of-range start value: one line naming it, no traceback, non-zero exit."""
    result = subprocess.run(['ros2', 'run', 'mrfob_control', 'controller', '--ros-args', '-p',
                             'sched_priority:=120'], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode != 0
    errors = [line for line in result.stderr.splitlines() if line.startswith('error: ')]
    assert len(errors) == 1 and 'sched_priority out of range' in errors[0], result.stderr
    assert 'Traceback' not in result.stderr


def test_a_controller_composed_with_its_plant_ticks_on_states_unless_told_otherwise(ros):
    """compose: controller + plant -> trigger state; without the plant, or told, the timer."""
    from mrfob_tools.compose import build_nodes

    def trigger(names, overrides=None):
        nodes = build_nodes(names, context=ros.context, overrides=overrides)
        try:
            return next(n.trigger for n in nodes if n.get_name() == 'controller')
        finally:
            for node in nodes:
                node.destroy_node()

    assert trigger(['controller', 'actuator', 'environment']) == 'state'
    assert trigger(['controller', 'reference']) == 'timer'
    assert trigger(['controller', 'actuator'], {
        'controller': [Parameter('trigger', value='timer')]}) == 'timer'
