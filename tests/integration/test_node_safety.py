"""Torque limit, command timeout, stale input and parameter validation of the real nodes."""

from __future__ import annotations

import math
import subprocess
import time

from mrfob_control.controller_node import ControllerNode
from mrfob_interfaces.msg import (
    ActuatorState,
    ControllerState,
    EnvironmentState,
    TorqueCommand,
    TorqueReference,
)
from mrfob_sim.actuator_node import ActuatorNode
from mrfob_sim.environment_node import EnvironmentNode
from mrfob_control.ros.timing import state_qos
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

pytestmark = pytest.mark.serial  # real-time timeouts, a starved executor

QOS = state_qos('realtime')


def _driver(ros):
    """Add a node for the test's own publishers and timers; return it."""
    return ros.add(Node('driver', context=ros.context))


def test_actuator_clamps_and_times_out_to_zero_torque(ros):
    """2 N m is applied as tau_max = 0.5 N m (flagged); 30 ms after the last command it is 0."""
    ros.add(ActuatorNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=500.0), Parameter('tau_max', value=0.5),
        Parameter('command_timeout', value=0.03)]))
    states = ros.probe('actuator_state', ActuatorState, QOS)
    node = _driver(ros)
    pub = node.create_publisher(TorqueCommand, 'tau_m_cmd', QOS)

    def send():
        msg = TorqueCommand()
        msg.tau_m = 2.0
        pub.publish(msg)

    timer = node.create_timer(0.005, send)
    assert ros.spin_until(lambda: any(m.saturated and m.tau_m == 0.5 for _, m in states))
    assert all(abs(m.tau_m) <= 0.5 for _, m in states)
    timer.cancel()
    stopped = time.monotonic()
    assert ros.spin_until(lambda: states and states[-1][1].command_timeout, timeout=5.0)
    first_zero = next(t for t, m in states if t > stopped and m.command_timeout)
    # Bound: timeout + one period + scheduling slack on a loaded 2-core machine.
    assert first_zero - stopped < 0.03 + 0.002 + 0.2
    ros.spin_for(0.05)
    late = [m for t, m in states if t > first_zero]
    assert late and all(m.tau_m == 0.0 and m.command_timeout for m in late)


def _feed_at_rest(node) -> None:
    """Publish tau_ref 0.5 N m and an actuator state at rest with tau_e 0.1 N m every 2 ms."""
    state_pub = node.create_publisher(ActuatorState, 'actuator_state', QOS)
    ref_pub = node.create_publisher(TorqueReference, 'tau_ref', QOS)

    def feed():
        ref = TorqueReference()
        ref.tau_ref = 0.5
        ref_pub.publish(ref)
        state = ActuatorState()
        state.tau_e = 0.1
        state_pub.publish(state)

    node.create_timer(0.002, feed)


def test_controller_commands_zero_on_stale_input_and_recovers(ros):
    """No actuator state: tau_m = 0 flagged stale; with fresh states the PD acts again."""
    # Full gains whatever the harness's jitter (at 500 Hz a tick 2 ms late scales them; that
    # is test_a_starved_controller_scales_its_gains_and_recovers).
    ros.add(ControllerNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=500.0), Parameter('mode', value='none'),
        Parameter('gain_scale_interval', value=0.0)]))
    out = ros.probe('controller_state', ControllerState, QOS)
    node = _driver(ros)
    assert ros.spin_until(lambda: len(out) >= 10)
    assert all(m.stale_input and m.tau_m == 0.0 for _, m in out)
    _feed_at_rest(node)
    assert ros.spin_until(lambda: any(not m.stale_input for _, m in out))
    fresh = [m for _, m in out if not m.stale_input][-1]
    # PD with feed-forward: u = tau_ref + P (tau_ref - tau_e) = 0.5 + 5 * 0.4 (+ D term)
    assert fresh.tau_err == pytest.approx(0.4)
    assert fresh.tau_m == pytest.approx(0.5 + 5.0 * 0.4, abs=1e-6)


@pytest.mark.parametrize(('name', 'value', 'reason'), [
    # J_r > 0 is an open bound: the node's schema states and checks it (no closed ROS range).
    ('J_r', math.nan, 'J_r = nan must be finite'),
    ('J_r', 0.1, 'Lemma 1'),
    ('J_r', 0.0, 'J_r = 0.0 must be > 0'),
    ('J_r', 2e6, 'J_r = 2000000.0 must be <= 1e+06'),
    ('omega_q', 0.0, 'omega_q'),
    ('P', -1.0, 'out of range'),
    ('mode', 'pid', "mode 'pid' is not one of none, model, mrfob, dob"),
    ('f_r', math.inf, 'value: inf'),
    ('tau_max', 'high', 'Wrong parameter type'),
])
def test_controller_rejects_bad_values_and_keeps_previous(ros, name, value, reason):
    """Each bad value is refused with a reason naming the rule; the previous value stays."""
    node = ros.add(ControllerNode(context=ros.context))
    before = node.get_parameter(name).value
    result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful
    assert reason in result.reason
    assert node.get_parameter(name).value == before
    assert node.core.params[0].J_r == pytest.approx(0.154)


def test_allow_non_passive_accepts_with_warning(ros):
    """With allow_non_passive the J_r < J_m setting is taken and reaches the core."""
    node = ros.add(ControllerNode(context=ros.context))
    assert node.set_parameters([Parameter('allow_non_passive', value=True)])[0].successful
    assert node.set_parameters([Parameter('J_r', value=0.1)])[0].successful
    assert node.core.params[0].J_r == 0.1
    # Switching the override off again while J_r = 0.1 is itself refused.
    result = node.set_parameters([Parameter('allow_non_passive', value=False)])[0]
    assert not result.successful and 'Lemma 1' in result.reason


def test_environment_validates_and_publishes_live_changes(ros):
    """J_e = 0 and NaN k_e are refused; a valid k_e change shows in environment_state."""
    env = ros.add(EnvironmentNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=500.0)]))
    states = ros.probe('environment_state', EnvironmentState, QOS)
    result = env.set_parameters([Parameter('J_e', value=0.0)])[0]
    assert not result.successful and 'J_e' in result.reason
    result = env.set_parameters([Parameter('k_e', value=math.nan)])[0]
    assert not result.successful and 'value: nan' in result.reason
    result = env.set_parameters([Parameter('schedule_t', value=[1.0])])[0]
    assert not result.successful and 'read-only' in result.reason
    assert env.set_parameters([Parameter('k_e', value=400.0)])[0].successful
    assert ros.spin_until(lambda: states and states[-1][1].k_e == 400.0)
    msg = states[-1][1]
    assert msg.j_e == 1.0 and msg.d_e == pytest.approx(2.0 * math.sqrt(400.0 * 1.0))


def test_ros2_run_refuses_a_non_passive_start_in_one_line(tmp_path):
    """Starting the controller with J_r < J_m exits 2 with one error line, no traceback."""
    result = subprocess.run(
        ['ros2', 'run', 'mrfob_control', 'controller', '--ros-args', '-p', 'J_r:=0.1'],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('error: passivity: ')
    assert 'Lemma 1' in lines[0] and 'Traceback' not in result.stderr


def test_actuator_applies_a_command_from_its_arrival_not_over_the_whole_interval(ros):
    """A command that arrives halfway through a late tick's interval counts from its arrival.

    The tick callbacks are driven by hand (the node is not spun): the interval runs from the
    plant's time t0 to t_end, the command of 2 N m arrives at a (bracketed by the clock reads
    around the call), 0 N m was in force before. The state's tau_m is the mean applied:
    2 (t_end - a) / (t_end - t0) to one RK4 step; integrating the interval with the newest
    command (the old behaviour) would report 2 N m.
    """
    node = ros.add(ActuatorNode(context=ros.context, parameter_overrides=[
        Parameter('command_timeout', value=5.0)]))
    assert node.interface == 'mrfob'
    now = lambda: node.get_clock().now().nanoseconds  # noqa: E731
    node.driver.tick()  # starts the plant clock
    t0 = node.driver.clock.t_ns
    time.sleep(0.01)
    msg = TorqueCommand()
    msg.tau_m = 2.0
    msg.header.stamp = node.get_clock().now().to_msg()
    before = now()
    node._on_command_realtime(msg)
    after = now()
    time.sleep(0.01)
    node.driver.tick()
    t_end = node.driver.clock.t_ns
    applied = node.plant.applied[0]
    h = node.driver.clock.h_ns
    low = 2.0 * (t_end - after - h) / (t_end - t0)
    high = 2.0 * (t_end - before + h) / (t_end - t0)
    assert t_end - t0 > 0.015e9
    assert low <= applied <= high
    assert applied < 1.5  # not the whole interval at 2 N m


def _estimates_with_skipped_states(ros, name, deliver, tick):
    """tau_frc_hat at the ticks of a controller fed a frictionless motor by hand (not spun).

    2 kHz states of a motor J_m = 0.14 kg m^2, no spring (tau_e = 0), with the applied torque
    alternating +20 / -20 N m from period to period (a derivative kick's size); the states
    with ``deliver(k)`` true reach the controller, and it ticks after the states with
    ``tick(k)`` true, 0.1 ms after their stamp. Returns {state index: tau_frc_hat} [N m].
    """
    controller = ros.add(ControllerNode(namespace=name, context=ros.context, parameter_overrides=[
        Parameter('gain_scale_interval', value=0.0)]))
    h_ns, J_m = 500_000, 0.14
    theta = theta_dot = 0.0
    out = {}
    for k in range(1, 201):
        tau = 20.0 if k % 2 else -20.0
        theta += theta_dot * h_ns * 1e-9 + 0.5 * tau / J_m * (h_ns * 1e-9) ** 2
        theta_dot += tau / J_m * h_ns * 1e-9
        state = ActuatorState()
        state.header.stamp.sec, state.header.stamp.nanosec = 1, k * h_ns
        state.theta, state.theta_dot, state.tau_e, state.tau_m = theta, theta_dot, 0.0, tau
        if deliver(k):
            controller.driver.on_state(state)
        if tick(k):
            controller.compute([0.0], controller.driver.state.value,
                               1_000_000_000 + k * h_ns + 100_000, stale=False)
            out[k] = float(controller.core.tau_frc_hat[0])
    return out


def test_the_observer_adds_up_the_torque_of_the_states_a_tick_skipped(ros):
    """Ticking after every second state, the estimate stays as right as ticking after each.

    True friction is 0 and the applied torque averages 0 over each pair of periods. Ticking
    after each state, tau_frc_hat ripples by +-0.085 N m (the 10 % of tau_m that J_r = 1.1 J_m
    attributes to friction, through Q). Ticking after every second one, the skipped state's
    tau_m is added up (MrfobIO.received): the mean over the 1 ms integrated is 0 N m. Had the
    skipped states not arrived (the old behaviour: the used state's -20 N m held over the whole
    1 ms), the estimate goes to -20 N m.
    """
    every = _estimates_with_skipped_states(ros, 'every', lambda k: True, lambda k: True)
    skipping = _estimates_with_skipped_states(ros, 'skipping', lambda k: True,
                                              lambda k: k % 2 == 0)
    lost = _estimates_with_skipped_states(ros, 'lost', lambda k: k % 2 == 0,
                                          lambda k: k % 2 == 0)
    late = [k for k in skipping if k > 100]
    assert max(abs(every[k]) for k in every if k > 100) == pytest.approx(0.085, abs=0.01)
    assert max(abs(skipping[k]) for k in late) < 0.01
    assert min(lost[k] for k in late) < -19.0


@pytest.mark.parametrize(('trigger', 'interface', 'depth'), [
    ('timer', 'mrfob', 8), ('state', 'mrfob', 1), ('timer', 'joint_state', 1)])
def test_the_state_subscription_queues_the_states_that_are_added_up(ros, trigger, interface,
                                                                       depth):
    """Depth 8 where every state is added up (trigger timer, mrfob); 1 where the newest is all."""
    controller = ros.add(ControllerNode(context=ros.context, parameter_overrides=[
        Parameter('trigger', value=trigger), Parameter('interface', value=interface)]))
    topic = '/actuator_state' if interface == 'mrfob' else '/joint_states'
    subs = [sub for sub in controller.subscriptions if sub.topic_name == topic]
    assert [sub.qos_profile.depth for sub in subs] == [depth]


def test_a_starved_controller_scales_its_gains_and_recovers(ros):
    """Starved for good (30 ms of every 40): every tick scaled; after it, full gains again.

    500 Hz, gain_scale_interval 8 ms (4 periods, above the harness's jitter). The executor
    stalls 30 ms of every 40 ms: the commands are held about 23 ms on average
    (CommandHold), s ~ 0.35, so every fresh tick after the first 0.2 s has tau_m = tau_ref +
    s P (tau_ref - tau_e) well below its full-gain 2.5 N m (a load of the machine only
    starves it more). With gain_scale_interval 0 the starved loop's ticks are at full gains.
    (That one late tick does not scale them: tests/control/test_gain_scale.py.)
    """
    controller = ros.add(ControllerNode(context=ros.context, parameter_overrides=[
        Parameter('rate_hz', value=500.0), Parameter('mode', value='none'),
        Parameter('gain_scale_interval', value=0.008)]))
    out = ros.probe('controller_state', ControllerState, QOS)
    node = _driver(ros)
    _feed_at_rest(node)

    def fresh_tau_m(seconds, stall, every, count=11):
        """Fresh tau_m of ``seconds`` of the stalled loop, longer until ``count`` of them.

        A loaded machine can take the 10 ms gaps between stalls too (7 fresh ticks in 1 s
        in one CI run), so the window grows until the test has its sample.
        """
        timer = node.create_timer(every, lambda: time.sleep(stall))  # the executor stops
        ros.spin_for(0.2)
        del out[:]
        ros.spin_for(seconds)
        ros.spin_until(lambda: sum(not m.stale_input for _, m in out) >= count, timeout=5.0)
        node.destroy_timer(timer)
        fresh = [m.tau_m for _, m in out if not m.stale_input]
        ros.spin_for(0.3)  # the hold measure forgets within its 0.1 s memory
        return fresh

    full = 0.5 + 5.0 * 0.4
    starved = fresh_tau_m(1.0, 0.03, 0.04)
    assert len(starved) > 10
    assert max(starved) < 0.5 + 0.5 * 5.0 * 0.4  # s < 0.5 on every tick
    controller.set_parameters([Parameter('gain_scale_interval', value=0.0)])
    unscaled = fresh_tau_m(1.0, 0.03, 0.04)
    assert len(unscaled) > 10
    assert all(t == pytest.approx(full, abs=1e-6) for t in unscaled)


def test_a_silent_joint_shows_its_own_environment_gap(ros):
    """Joint b's environment stops, a's keeps coming: b's gap >= 0.9 s, a's < 0.5 s.

    The cut is per joint, so the meter /diagnostics reports for environment_timeout is too:
    one meter for all joints showed a's 5 ms arrivals and hid b's silence.
    """
    from diagnostic_msgs.msg import DiagnosticArray

    ros.add(ActuatorNode(context=ros.context, parameter_overrides=[
        Parameter('joints', value=['a', 'b']), Parameter('interface', value='joint_state'),
        Parameter('rate_hz', value=200.0)]))
    windows = []

    def take(msg) -> None:
        for st in msg.status:
            if st.name == 'actuator: plant' and st.values:
                windows.append((time.monotonic(), {kv.key: kv.value for kv in st.values}))
    node = _driver(ros)
    node.create_subscription(DiagnosticArray, '/diagnostics', take, 10)
    pubs = {j: node.create_publisher(EnvironmentState, f'{j}/environment_state', QOS)
            for j in ('a', 'b')}
    silent = set()

    def send() -> None:
        for j, pub in pubs.items():
            if j not in silent:
                msg = EnvironmentState()
                msg.header.stamp = node.get_clock().now().to_msg()
                pub.publish(msg)
    node.create_timer(0.005, send)
    assert ros.spin_until(lambda: len(windows) >= 2, timeout=20.0), 'no /diagnostics'
    _, both = windows[-1]
    assert float(both['b: longest environment gap [s]']) < 0.5
    silent.add('b')
    t_silent = time.monotonic()
    # The first window that opened after the silence began (one per second).
    assert ros.spin_until(lambda: sum(t > t_silent + 1.0 for t, _ in windows) >= 2,
                          timeout=20.0), 'no /diagnostics after the silence'
    _, w = next((t, w) for t, w in windows if t > t_silent + 1.0)
    gap_a, gap_b = (float(w[f'{j}: longest environment gap [s]']) for j in ('a', 'b'))
    assert gap_a < 0.5
    assert gap_b >= 0.9
    assert float(w['longest environment gap [s]']) == gap_b
    assert float(w['b: longest environment gap ever [s]']) >= gap_b
    assert float(w['a: longest environment gap ever [s]']) < 0.5
    # The counter mrfob_tools.failsafe reads: b's writer is silent, not dead (its process is
    # this one), so no cut was taken for a death.
    assert w['writer deaths'] == '0'
