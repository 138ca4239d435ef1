"""Lost, stale, delayed and duplicated topics: zero torque in bounded time, flags, no spikes.

The real nodes run in this process on one executor (tests/faults/conftest.py); a node is
"stopped" by taking it off the executor and destroying it, so its topics go away mid-run.
Bounds (printed with -s, asserted):

- lockstep, controller lost: the first period without a command runs at 0 N m (no period
  ever holds an old command), i.e. zero torque within 1 control period of simulation time,
  after ``lockstep_timeout`` of wall time;
- realtime, controller lost: zero torque within ``command_timeout`` plus one period plus
  scheduling slack [ms].
"""

from __future__ import annotations

import math
import time

from mrfob_control.controller_node import ControllerNode
from mrfob_control.reference_node import ReferenceNode
from mrfob_interfaces.msg import ActuatorState, ControllerState, EnvironmentState, \
    TorqueCommand, TorqueReference
from mrfob_sim.actuator_node import ActuatorNode
from mrfob_sim.environment_node import EnvironmentNode
from mrfob_control.ros.timing import ns_from_stamp, stamp_from_ns, state_qos
from mrfob_tools.stack import node_parameters, run_stack
import numpy as np
import pytest
from short_scenarios import compressed_fig7
from rclpy.node import Node
from rclpy.parameter import Parameter

pytestmark = pytest.mark.serial  # wall-clock timeouts and real-time bounds

LOCKSTEP = state_qos('lockstep')
REALTIME = state_qos('realtime')
RT_RATE = 500.0  # Hz: realtime tests run four nodes in one process on a shared 2-core machine
LOCKSTEP_TIMEOUT = 0.05  # s (wall)


@pytest.fixture(scope='module')
def scenario():
    """Fig. 7 compressed: square wave at 2 Hz, soft environment switching to stiff at 0.2 s."""
    return compressed_fig7(0.4, switch_at=0.2, frequency=2.0)


def _params(scenario, timing, **actuator):
    params = node_parameters(scenario, scenario.controllers[3], timing=timing)
    params['actuator']['duration'] = 0.0  # run until the test stops it
    if timing == 'realtime':
        for name in ('actuator', 'environment', 'controller'):
            params[name]['rate_hz'] = RT_RATE
        params['reference']['rate_hz'] = 100.0
    params['actuator'].update(actuator)
    return params


def _make(ros, cls, params):
    return ros.add(cls(context=ros.context,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]))


def _stack(ros, params):
    """Build controller, reference, environment, then the actuator (it starts the run)."""
    nodes = {'controller': _make(ros, ControllerNode, params['controller']),
             'reference': _make(ros, ReferenceNode, params['reference']),
             'environment': _make(ros, EnvironmentNode, params['environment'])}
    nodes['actuator'] = _make(ros, ActuatorNode, params['actuator'])
    return nodes


# ------------------------------------------------------------------------------------------
# lockstep
# ------------------------------------------------------------------------------------------
def test_lockstep_controller_lost_gives_zero_torque_within_one_period_and_recovers(
        ros, scenario):
    """The first period without a command runs at 0 N m; a new controller resumes the loop."""
    params = _params(scenario, 'lockstep', lockstep_timeout=LOCKSTEP_TIMEOUT,
                     lockstep_resend=0.02)
    nodes = _stack(ros, params)
    act = nodes['actuator']
    states = ros.probe('actuator_state', ActuatorState, LOCKSTEP)
    assert ros.spin_until(lambda: act.step >= 200, timeout=60.0), act.step
    ctl = nodes['controller']
    ros.remove(ctl)
    last = ctl.last_step  # the last tick computed: its command is the last one that exists
    t_stop = time.monotonic()
    assert ros.spin_until(lambda: any(m.command_timeout for _, m in states), timeout=10.0)
    t_zero = next(t for t, m in states if m.command_timeout)
    assert ros.spin_until(lambda: act.step >= last + 6, timeout=10.0)
    by_k = {}
    for _, m in states:
        by_k.setdefault(round(ns_from_stamp(m.header.stamp) / act.clock.period_ns), m)
    # (a 50 ms stall of this loaded process before can time out a period too: not this test)
    first_zero = min(k for k, m in by_k.items() if m.command_timeout and k > last)
    # State k reports the torque of period k-1 -> k: period `last` had its command, period
    # last + 1 (the first without one) already ran at 0 N m.
    assert first_zero == last + 2
    assert all(by_k[k].tau_m == 0.0 and by_k[k].command_timeout
               for k in range(last + 2, act.step + 1) if k in by_k)
    assert not by_k[last + 1].command_timeout and by_k[last + 1].tau_m != 0.0
    wall_ms = (t_zero - t_stop) * 1e3
    print(f'\nlockstep, controller lost: zero torque from the first period without a command '
          f'(k = {last + 1}, bound 1 period = {act.period * 1e3:g} ms sim time), after '
          f'{wall_ms:.0f} ms wall (lockstep_timeout {LOCKSTEP_TIMEOUT * 1e3:g} ms)')
    assert wall_ms < LOCKSTEP_TIMEOUT * 1e3 + 500.0

    # A controller comes back: commands again, flags clear, the loop runs at full speed.
    k_back = act.step
    _make(ros, ControllerNode, params['controller'])
    assert ros.spin_until(lambda: act.step >= k_back + 100, timeout=30.0)
    back = [m for _, m in states if ns_from_stamp(m.header.stamp) > k_back * act.clock.period_ns]
    resumed = [m for m in back if not m.command_timeout]
    assert resumed and any(m.tau_m != 0.0 for m in resumed)
    assert not back[-1].command_timeout


def test_lockstep_environment_lost_is_flagged_and_time_stands_still(ros, scenario):
    """Lockstep, environment lost: flagged by both, no step taken, the re-sent state unchanged."""
    params = _params(scenario, 'lockstep', lockstep_timeout=LOCKSTEP_TIMEOUT,
                     lockstep_resend=0.02)
    nodes = _stack(ros, params)
    act = nodes['actuator']
    states = ros.probe('actuator_state', ActuatorState, LOCKSTEP)
    ctl_states = ros.probe('controller_state', ControllerState, LOCKSTEP)
    assert ros.spin_until(lambda: act.step >= 200, timeout=60.0)
    # Before this, a stalled DDS delivery (load, dead peers of earlier tests) may have
    # flagged a state late by more than lockstep_timeout, rightly; only what follows counts.
    t_removed = time.monotonic()
    ros.remove(nodes['environment'])
    k_stop = act.step
    assert ros.spin_until(lambda: any(m.environment_lost for t, m in states if t > t_removed)
                          and any(m.environment_lost for t, m in ctl_states if t > t_removed),
                          timeout=10.0)
    ros.spin_for(0.3)
    assert act.step == k_stop  # simulation time stood still
    flagged = [m for t, m in states if m.environment_lost and t > t_removed]
    assert {ns_from_stamp(m.header.stamp) for m in flagged} == {k_stop * act.clock.period_ns}
    assert len({(m.theta, m.theta_dot, m.tau_e, m.tau_m) for m in flagged}) == 1
    lost = [m for t, m in ctl_states if m.environment_lost and t > t_removed]
    assert {ns_from_stamp(m.header.stamp) for m in lost} == {k_stop * act.clock.period_ns}
    assert all(math.isfinite(m.tau_m) and abs(m.tau_m) <= params['controller']['tau_max']
               for m in lost)


class _ScriptedPeer(Node):
    """Environment and controller stand-in: answers every state, the last one only late.

    It publishes q = 0 for t_(k+1) and 0 N m for t_k on each state t_k, except that the command
    for ``final`` is sent only after ``final`` has arrived ``answer_final_after`` times
    (0 = never): the lost-last-message case.
    """

    def __init__(self, context, period_ns, final, answer_final_after):
        super().__init__('scripted_peer', context=context)
        self.period_ns, self.final, self.answer_after = period_ns, final, answer_final_after
        self.final_seen = 0
        self._env = self.create_publisher(EnvironmentState, 'environment_state', LOCKSTEP)
        self._cmd = self.create_publisher(TorqueCommand, 'tau_m_cmd', LOCKSTEP)
        self.create_subscription(ActuatorState, 'actuator_state', self._on_state, LOCKSTEP)
        # State t_0 until the actuator has matched and started (volatile QoS).
        self._start = self.create_timer(0.02, lambda: self._send_env(0))

    def _send_env(self, k):
        msg = EnvironmentState()
        msg.header.stamp = stamp_from_ns(k * self.period_ns)
        self._env.publish(msg)

    def _on_state(self, state):
        self._start.cancel()
        k = round(ns_from_stamp(state.header.stamp) / self.period_ns)
        self._send_env(k + 1)
        if k == self.final:
            self.final_seen += 1
            if self.final_seen != self.answer_after:
                return
        cmd = TorqueCommand()
        cmd.header.stamp = state.header.stamp
        self._cmd.publish(cmd)


@pytest.mark.parametrize('answer_final_after', [3, 0])
def test_lockstep_last_state_is_resent_until_answered(ros, scenario, answer_final_after):
    """With a duration, the run ends only once the last state is answered (or timed out).

    Exiting right after publishing the last state could lose it, and with it the controller's
    last tick (seen once in CI: 1000 of 1001 ticks).
    """
    params = _params(scenario, 'lockstep', lockstep_timeout=0.3, lockstep_resend=0.02)
    params['actuator']['duration'] = 0.002  # 4 periods at 2 kHz
    period_ns = round(1e9 / params['actuator']['rate_hz'])
    final = round(0.002e9 / period_ns)
    peer = ros.add(_ScriptedPeer(ros.context, period_ns, final, answer_final_after))
    act = _make(ros, ActuatorNode, params['actuator'])
    assert ros.spin_until(lambda: act.step == final, timeout=10.0)
    t_end = time.monotonic()
    assert ros.spin_until(lambda: act.finished, timeout=10.0)
    waited = time.monotonic() - t_end
    assert act.step == final  # no step beyond the duration
    seen = peer.final_seen
    ros.spin_for(0.1)
    assert peer.final_seen == seen  # nothing re-sent once the run is over
    if answer_final_after:
        # Re-sent until answered (one more copy may cross the answer under load).
        assert answer_final_after <= seen <= answer_final_after + 1
        assert waited < 0.3
    else:
        assert peer.final_seen >= 0.3 / 0.02 // 2  # re-sent every lockstep_resend or so
        # Then ended after lockstep_timeout, counted from the last step (which this test
        # sees up to a spin later than the node: hence the 50 ms).
        assert 0.3 - 0.05 <= waited < 1.5


# ------------------------------------------------------------------------------------------
# realtime
# ------------------------------------------------------------------------------------------
def _first_after(states, t0, pred):
    return next((t for t, m in states if t > t0 and pred(m)), None)


def test_realtime_controller_lost_gives_zero_torque_within_the_timeout_and_recovers(
        ros, scenario):
    """Realtime, controller lost: 0 N m flagged within command_timeout + slack; recovers."""
    params = _params(scenario, 'realtime')
    timeout = params['actuator'].get('command_timeout', 0.01)
    params['actuator']['command_timeout'] = timeout
    nodes = _stack(ros, params)
    states = ros.probe('actuator_state', ActuatorState, REALTIME)
    assert ros.spin_until(lambda: sum(not m.command_timeout and m.tau_m != 0.0
                                      for _, m in states) > 50, timeout=30.0)
    ros.remove(nodes['controller'])
    t_stop = time.monotonic()
    assert ros.spin_until(lambda: _first_after(states, t_stop, lambda m: m.command_timeout),
                          timeout=10.0)
    t_zero = _first_after(states, t_stop, lambda m: m.command_timeout)
    ros.spin_for(0.2)
    later = [m for t, m in states if t > t_zero]
    # All at 0 N m. The flag may drop for a period: the removed controller's last word is an
    # explicit 0 N m (ControllerNode.destroy_node), which can arrive after the cut and is
    # then applied as a command; once it is older than the timeout the flag is back.
    assert later and all(m.tau_m == 0.0 for m in later)
    assert later[-1].command_timeout
    delay_ms = (t_zero - t_stop) * 1e3
    bound_ms = (timeout + 1.0 / RT_RATE) * 1e3 + 150.0  # + scheduling slack, loaded machine
    print(f'\nrealtime, controller lost: zero torque after {delay_ms:.1f} ms (command_timeout '
          f'{timeout * 1e3:g} ms + 1 period {1e3 / RT_RATE:g} ms; asserted < {bound_ms:g} ms)')
    assert delay_ms < bound_ms
    t_back = time.monotonic()
    _make(ros, ControllerNode, params['controller'])
    assert ros.spin_until(lambda: _first_after(states, t_back, lambda m: not m.command_timeout
                                               and m.tau_m != 0.0), timeout=20.0)


def test_realtime_environment_lost_is_flagged_zero_torque_and_bounded(ros, scenario):
    """Realtime, environment lost: both flag it at 0 N m, theta bounded; recovers."""
    params = _params(scenario, 'realtime')
    nodes = _stack(ros, params)
    states = ros.probe('actuator_state', ActuatorState, REALTIME)
    ctl_states = ros.probe('controller_state', ControllerState, REALTIME)
    assert ros.spin_until(lambda: sum(not m.stale_input for _, m in ctl_states) > 100,
                          timeout=30.0)
    # 1 s more, so that 'before' holds the step response's peak: right after the first 100
    # ticks it was 1.0-2.4 N m from run to run, and the environment's loss, flagged
    # environment_timeout after its removal (its writer's process is this one and runs on, so
    # mrfob_control.ros.writers gives no earlier cut), could land on the low side
    # (2.4 > 2 x 1.0 + 0.1).
    ros.spin_for(1.0)
    before = max(abs(m.tau_e) for _, m in states)
    ros.remove(nodes['environment'])
    t_stop = time.monotonic()
    assert ros.spin_until(
        lambda: _first_after(states, t_stop, lambda m: m.environment_lost)
        and _first_after(ctl_states, t_stop, lambda m: m.environment_lost), timeout=10.0)
    t_flag = _first_after(states, t_stop, lambda m: m.environment_lost)
    ros.spin_for(0.5)
    lost = [m for t, m in states if t > t_flag]
    assert lost and all(m.environment_lost and m.tau_m == 0.0 for m in lost)
    assert all(math.isfinite(m.theta) and abs(m.tau_e) <= 2.0 * before + 0.1 for m in lost), (
        f'|tau_e| up to {max(abs(m.tau_e) for m in lost):.3f} N m while lost, {before:.3f} '
        f'before; flagged after {(t_flag - t_stop) * 1e3:.1f} ms')
    ctl_lost = [m for t, m in ctl_states if t > t_flag + 0.05]
    assert ctl_lost and all(m.environment_lost and m.tau_m == 0.0 for m in ctl_lost)
    print(f'\nrealtime, environment lost: flagged after {(t_flag - t_stop) * 1e3:.1f} ms '
          f'(environment_timeout {nodes["actuator"].environment_timeout * 1e3:g} ms); '
          f'|tau_e| <= {max(abs(m.tau_e) for m in lost):.3f} N m while lost '
          f'({before:.3f} N m before)')
    t_back = time.monotonic()
    _make(ros, EnvironmentNode, params['environment'])
    assert ros.spin_until(lambda: _first_after(states, t_back, lambda m: not m.environment_lost)
                          and _first_after(ctl_states, t_back,
                                           lambda m: not m.environment_lost), timeout=20.0)


def test_realtime_burst_of_delayed_and_duplicated_states_makes_no_torque_spike(ros):
    """Delayed and duplicated states in a burst: none used out of order, no tau_m spike."""
    # PD only (mode none): its tick-to-tick change is smooth, so a spike would stand out.
    ctl = _make(ros, ControllerNode, {'rate_hz': RT_RATE, 'stale_periods': 1000,
                                      'mode': 'none'})
    out = ros.probe('controller_state', ControllerState, REALTIME)
    feeder = ros.add(Node('fake_actuator', context=ros.context))
    pub = feeder.create_publisher(ActuatorState, 'actuator_state', REALTIME)
    ref_pub = feeder.create_publisher(TorqueReference, 'tau_ref', REALTIME)
    history = []

    def state_at(t, stamp_ns):
        m = ActuatorState()
        m.header.stamp = stamp_from_ns(stamp_ns)
        m.tau_e = 0.2 + 0.5 * t  # a ramp: a state used out of order shows as a decrease
        m.theta = m.tau_e / 58.0
        m.theta_dot = 0.5 / 58.0
        return m

    def feed():
        t = len(history) / RT_RATE  # sample time: no jump in tau_e across the pause below
        m = state_at(t, feeder.get_clock().now().nanoseconds)
        history.append(m)
        pub.publish(m)
        r = TorqueReference()
        r.tau_ref = 0.6
        ref_pub.publish(r)

    feed_timer = feeder.create_timer(1.0 / RT_RATE, feed)
    assert ros.spin_until(lambda: sum(not m.stale_input for _, m in out) > 150, timeout=30.0)
    normal = np.abs(np.diff([m.tau_m for _, m in out if not m.stale_input][-100:]))
    t_burst = time.monotonic()
    latest = history[-1]
    # The feed pauses so that the burst is the newest input (a delayed state last): the
    # controller's ticks in the pause use whatever it kept from the burst.
    feed_timer.cancel()
    for i in range(50):
        pub.publish(latest)  # duplicates
        pub.publish(history[-25 - i])  # delayed: 50-150 ms old at 500 Hz
    ros.spin_for(0.05)
    feed_timer.reset()
    ros.spin_for(0.25)
    window = [m for t, m in out if t > t_burst - 0.02]
    burst = np.abs(np.diff([m.tau_m for m in window]))
    used = np.array([m.tau_e for m in window])
    print(f'\nburst of 100 delayed/duplicated states: max |d tau_m| = {burst.max():.4f} N m '
          f'per tick (normal {normal.max():.4f} N m); tau_e used '
          f'{"never" if np.all(np.diff(used) >= 0) else "DID"} go back')
    assert np.all(np.isfinite(burst))
    assert np.all(np.diff(used) >= 0)  # no delayed state was ever used
    # A delayed state (tau_e 25-75 mN m lower) would kick P and D by > 1 N m. The floor is
    # half that: a starved feeder's timer catches up in bursts, several ramp steps in one
    # tick, and D turns them into a step too (0.30 N m on a loaded machine).
    bound = max(3.0 * normal.max(), 0.5)
    assert burst.max() <= bound
    assert ctl.tick > 0


def test_realtime_burst_of_delayed_commands_is_not_applied(ros):
    """Delayed commands of 5 N m (stamped 100 ms ago) in a burst never reach the motor."""
    act = _make(ros, ActuatorNode, {'rate_hz': RT_RATE, 'command_timeout': 0.2})
    states = ros.probe('actuator_state', ActuatorState, REALTIME)
    fake = ros.add(Node('fake_controller', context=ros.context))
    pub = fake.create_publisher(TorqueCommand, 'tau_m_cmd', REALTIME)

    def command(tau, age=0.0):
        m = TorqueCommand()
        m.header.stamp = stamp_from_ns(fake.get_clock().now().nanoseconds - int(age * 1e9))
        m.tau_m = tau
        pub.publish(m)

    fake.create_timer(1.0 / RT_RATE, lambda: command(1.0))
    assert ros.spin_until(lambda: sum(m.tau_m == 1.0 for _, m in states) > 20, timeout=20.0)
    t_burst = time.monotonic()
    for _ in range(100):
        command(5.0, age=0.1)
    ros.spin_for(0.3)
    after = [m.tau_m for t, m in states if t > t_burst]
    assert after and set(after) == {1.0}, sorted(set(after))
    assert act.step > 0


def test_lockstep_duplicated_and_delayed_messages_leave_the_run_bit_identical(scenario):
    """Duplicated and 5-steps-late messages on four topics leave a lockstep run bit-identical."""
    topics = {'actuator_state': ActuatorState, 'tau_m_cmd': TorqueCommand,
              'environment_state': EnvironmentState, 'tau_ref': TorqueReference}
    injectors = []

    class Injector(Node):
        def __init__(self, context):
            super().__init__('injector', context=context)
            self.sent = 0
            self.pubs, self.past = {}, {}
            for topic, cls in topics.items():
                self.pubs[topic] = self.create_publisher(cls, topic, LOCKSTEP)
                self.past[topic] = []
                self.create_subscription(cls, topic, lambda m, t=topic: self._on(t, m),
                                         LOCKSTEP)

        def _on(self, topic, msg):
            # Only a stamp seen for the first time is echoed: the injector's own echoes (and
            # the nodes' re-sends) come back here and must not multiply.
            stamp = ns_from_stamp(msg.header.stamp)
            past = self.past[topic]
            if any(s == stamp for s, _ in past):
                return
            past.append((stamp, msg))
            if len(past) > 5:
                self.pubs[topic].publish(msg)  # duplicated twice
                self.pubs[topic].publish(msg)
                self.pubs[topic].publish(past[-6][1])  # and one 5 steps late
                self.sent += 3
            del past[:-8]

    def extra(context):
        injectors.append(Injector(context))
        return injectors

    spec = scenario.controllers[3]
    clean = run_stack(scenario, spec, duration=0.25, timeout=120.0)
    noisy = run_stack(scenario, spec, duration=0.25, timeout=120.0, extra_nodes=extra)
    print(f'\nlockstep: {injectors[0].sent} duplicated/delayed messages injected')
    assert injectors[0].sent > 500
    for name in ('t', 'tau_ref', 'tau_e', 'tau_m', 'u', 'tau_frc_hat', 'theta_dot', 'E_frc'):
        np.testing.assert_array_equal(getattr(noisy, name), getattr(clean, name), err_msg=name)
