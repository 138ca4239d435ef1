"""The controller on a robot's terms: JointState in, Float64MultiArray effort commands out.

Launch-free: real nodes in this process, a probe standing in for joint_state_broadcaster and
a ForwardCommandController. Names come in another order and with an extra joint; a NaN on one
joint stops that joint only; deactivate sends one all-zero command, then silence;
/diagnostics has one status per node with each joint's passivity verdict; a 2-joint lockstep
run in this profile equals the two single-joint runs bit for bit.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from mrfob_control.controller_node import ControllerNode
from mrfob_control.interfaces import COMMAND_QOS
from mrfob_control.ros.timing import state_qos
from mrfob_interfaces.msg import ControllerStateArray
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from short_scenarios import compressed_fig7
from std_msgs.msg import Float64MultiArray

pytestmark = pytest.mark.serial  # elapsed-time filters in real time

QOS = state_qos('realtime')


def _controller(ros, **params):
    """Build a 2-joint controller (a: MR-FOB, b: PD only) in the joint_state profile."""
    base = {'joints': ['a', 'b'], 'interface': 'joint_state', 'rate_hz': 100.0,
            'trigger': 'state', 'b.mode': 'none'}
    base.update(params)
    return ros.add(ControllerNode(context=ros.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in base.items()]))


def _robot(ros):
    """Build a probe that publishes JointState and the reference, records the commands."""
    node = ros.add(Node('robot', context=ros.context))
    states = node.create_publisher(JointState, 'joint_states', QOS)
    ref = node.create_publisher(Float64MultiArray, 'controller/reference', 10)
    cmds = []
    node.create_subscription(Float64MultiArray, '/effort_controller/commands',
                             lambda m: cmds.append(list(m.data)), COMMAND_QOS)
    return node, states, ref, cmds


def _joint_state(node, effort_a=0.1, effort_b=0.2):
    """Names in another order than the controller's joints, and an extra joint."""
    m = JointState(name=['extra', 'b', 'a'], position=[9.0, 0.0, 0.0],
                   velocity=[9.0, 0.0, 0.0], effort=[9.0, effort_b, effort_a])
    m.header.stamp = node.get_clock().now().to_msg()
    return m


def _feed_until(ros, node, states, ref, cmds, n, **efforts):
    """Publish JointStates (and the reference) until n more commands came; return them."""
    start = len(cmds)
    ok = ros.spin_until(lambda: (states.publish(_joint_state(node, **efforts)),
                                 ref.publish(Float64MultiArray(data=[0.5, 0.3])),
                                 len(cmds) >= start + n)[-1], timeout=20.0)
    assert ok, f'{len(cmds) - start} of {n} commands'
    return cmds[start:]


def _settled(ros, node, states, ref, cmds, tol: float, timeout: float = 20.0):
    """Feed states until b's command is within ``tol`` of 0.8 N m (or timeout); return them.

    Without a pause: with trigger = state, 50 ms without states scale the gains for the next
    0.16 s (gain_scale_interval), and a machine fast enough to answer 40 states in 8 ms may
    never settle between such pauses.
    """
    deadline = time.monotonic() + timeout
    start = len(cmds)
    got = _feed_until(ros, node, states, ref, cmds, 40)
    while abs(got[-1][1] - 0.8) >= tol and time.monotonic() < deadline:
        got = _feed_until(ros, node, states, ref, cmds, 40)
    return cmds[start:]


def test_commands_in_joint_order_from_names_in_any_order(ros):
    """Two finite commands per state, a's first: u = tau_ref + P (tau_ref - tau_e) at rest."""
    _controller(ros)
    node, states, ref, cmds = _robot(ros)
    got = _feed_until(ros, node, states, ref, cmds, 40)
    assert all(len(c) == 2 and all(math.isfinite(v) for v in c) for c in got)
    # b (PD only) at rest with tau_ref 0.3, tau_e 0.2: 0.3 + 5 * 0.1 once the D term decays.
    # It decays over elapsed time (trigger state: 40 ticks may take only ~20 ms), and a late
    # tick of the harness scales the gains for a while (gain_scale_interval; seen in 1 of 4
    # runs beside other tests): feed until it has settled.
    got = _settled(ros, node, states, ref, cmds, 1e-6)
    assert got[-1][1] == pytest.approx(0.8, abs=1e-6)
    assert abs(got[-1][0]) > 0.0


def test_nan_on_one_joint_stops_that_joint_only(ros):
    """NaN effort on a: a's command is 0 N m with a fault; b's stays what it was.

    Full gains whatever the harness's jitter (gain_scale_interval 0): a stall of this loaded
    process between two states would scale b's gains for a while, which is not a's fault.
    """
    _controller(ros, gain_scale_interval=0.0)
    node, states, ref, cmds = _robot(ros)
    # Until b's D term has decayed (elapsed time, not a count of commands: 40 came within
    # 20 ms once, b then 0.083 N m off).
    before = _settled(ros, node, states, ref, cmds, 1e-3)[-1]
    outs = []  # a's controller state: joint 0 of the one ControllerStateArray per tick
    node.create_subscription(ControllerStateArray, 'controller_state',
                             lambda m: outs.append(m), QOS)
    after = _feed_until(ros, node, states, ref, cmds, 10, effort_a=math.nan)
    # A command or two may answer a clean state still in flight; from the first NaN on:
    first = next(i for i, c in enumerate(after) if c[0] == 0.0)
    assert first <= 2 and all(c[0] == 0.0 for c in after[first:])
    # b runs on undisturbed: at rest its command only closes in on 0.8 N m (the D term of
    # the first step still decaying), never moved by a's fault.
    gaps = [abs(c[1] - 0.8) for c in [before, *after]]
    assert gaps[0] < 1e-3 and all(g2 <= g1 + 1e-15 for g1, g2 in zip(gaps, gaps[1:], strict=False))
    assert ros.spin_until(lambda: any(o.fault[0] for o in outs), timeout=10.0)
    assert next(o.fault[0] for o in outs if o.fault[0]) == 'position or effort not finite'
    assert all(o.joint_names == ['a', 'b'] and not o.fault[1] for o in outs)


def test_deactivate_sends_zeros_once_then_nothing(ros):
    """Lifecycle deactivate: one all-zero command, then silence while states keep coming."""
    ctl = _controller(ros)
    node, states, ref, cmds = _robot(ros)
    _feed_until(ros, node, states, ref, cmds, 20)
    n = len(cmds)
    ctl.trigger_deactivate()
    assert not ctl.active
    ros.spin_until(lambda: (states.publish(_joint_state(node)), False)[-1], timeout=1.0)
    # Commands sent before the transition may still arrive first (in flight, non-zero);
    # then exactly one all-zero command, and nothing after it.
    late = cmds[n:]
    assert late[-1] == [0.0, 0.0] and late.count([0.0, 0.0]) == 1, late
    assert len(late) <= 3, late
    ctl.trigger_activate()
    assert _feed_until(ros, node, states, ref, cmds, 5)


def test_diagnostics_carry_each_joints_passivity_verdict(ros):
    """One status for the controller: lifecycle, rate and a's, b's passivity verdicts."""
    _controller(ros)
    node, states, ref, cmds = _robot(ros)
    diag = []
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diag.append(m),
                             QoSProfile(depth=10))
    ros.spin_until(lambda: (states.publish(_joint_state(node)),
                            any(s.name.startswith('controller') for m in diag
                                for s in m.status))[-1], timeout=20.0)
    status = next(s for m in diag for s in m.status if s.name.startswith('controller'))
    values = {kv.key: kv.value for kv in status.values}
    assert values['lifecycle'] == 'active'
    assert values['a passive (continuous)'] == 'yes'
    assert values['a passive (sampled 100 Hz)'] in ('yes', 'no')
    assert values['b passive (continuous)'] == 'n/a (not an MR-FOB)'
    assert status.level in (b'\x00', b'\x01')


def test_per_joint_parameters_are_refused_for_that_joint_only(ros):
    """a.J_r = 0.1 breaks Lemma 1 for a: refused naming a; plain J_r does not exist here."""
    ctl = _controller(ros, **{'b.mode': 'mrfob'})
    r = ctl.set_parameters([Parameter('a.J_r', value=0.1)])[0]
    assert not r.successful and r.reason.startswith('a.J_r: passivity: ')
    assert 'Lemma 1' in r.reason
    assert ctl.set_parameters([Parameter('b.J_r', value=0.2)])[0].successful
    assert [p.J_r for p in ctl.core.params] == [pytest.approx(0.154), 0.2]
    from rclpy.exceptions import ParameterNotDeclaredException
    with pytest.raises(ParameterNotDeclaredException, match='did you mean'):
        ctl.set_parameters([Parameter('J_r', value=0.2)])


def test_two_joint_lockstep_equals_the_two_single_joint_runs():
    """joint1 and joint2 of one joint_state lockstep stack == two mrfob stacks, bit for bit."""
    from mrfob_tools.stack import joint_node_parameters, run_stack

    sc = compressed_fig7(duration=0.3, switch_at=0.15, frequency=5.0)
    runs = [(sc, sc.controllers[3]), (sc, sc.controllers[2])]
    singles = [run_stack(s, spec, timeout=120.0) for s, spec in runs]
    got = []

    def probes(context):
        node = Node('joints_probe', context=context)
        node.create_subscription(ControllerStateArray, 'controller_state', got.append,
                                 state_qos('lockstep'))
        return [node]

    params = joint_node_parameters(runs, ['joint1', 'joint2'])
    run_stack(sc, None, params=params, collect=False, extra_nodes=probes, timeout=120.0,
              drain=0.5)
    rows = sorted(got, key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
    assert rows and all(m.joint_names == ['joint1', 'joint2'] for m in rows)
    for j, single in enumerate(singles):
        assert len(rows) == len(single.t)
        np.testing.assert_array_equal([m.tau_e[j] for m in rows], single.tau_e)
        np.testing.assert_array_equal([m.tau_m[j] for m in rows], single.tau_m)
        np.testing.assert_array_equal([m.tau_frc_hat[j] for m in rows], single.tau_frc_hat)


def test_destroying_an_active_controller_sends_zeros_once(ros):
    """Ctrl-C (the node destroyed while active, real time): one all-zero command, then none."""
    ctl = _controller(ros)
    node, states, ref, cmds = _robot(ros)
    _feed_until(ros, node, states, ref, cmds, 20)
    n = len(cmds)
    ros.remove(ctl)
    ros.spin_until(lambda: (states.publish(_joint_state(node)), False)[-1], timeout=1.0)
    late = cmds[n:]
    assert late and late[-1] == [0.0, 0.0] and late.count([0.0, 0.0]) == 1, late
