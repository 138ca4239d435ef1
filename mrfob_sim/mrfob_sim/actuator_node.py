"""Simulated series-elastic actuator node: eq. (1) with friction, spring and torque limit.

    J_m theta'' = tau_m - tau_e - tau_frc,   tau_e = k (theta - q)

One SEA per joint of ``joints`` (:mod:`mrfob_sim.sim_joint`): the node integrates theta, theta'
(RK4 sub-steps of ``h``, the latest torque command held), forms the spring torque from the
environment's published q, q' (split coupling, see :mod:`mrfob_sim.core.integrator`), clamps
the command to +-``tau_max`` and falls back to zero torque when commands stop. Each joint
publishes ``actuator_state`` and ``sim_ground_truth`` (true friction torque and dissipated
energy, eq. 19) at every period. Measurement noise (``noise.theta``, ``noise.theta_dot``,
``noise.tau_e`` > 0, :mod:`mrfob_sim.core.sensor_noise`) is added to what ``actuator_state``
reports, as a real encoder and torque sensor would; the physics keeps the exact state, which
the joint then also publishes on ``sim_coupling`` for the environment node (started with
``-r actuator_state:=sim_coupling``; ``mrfob_tools.stack`` does this). Commands
(``interface``): ``mrfob_interfaces/TorqueCommand`` on ``tau_m_cmd`` (one joint), or the
ros2_control conventions (``joint_state``): the node then also publishes
``sensor_msgs/JointState`` on ``joint_states`` (position theta, velocity theta', effort
tau_e) and takes ``std_msgs/Float64MultiArray`` effort commands on ``commands_topic`` in
``joints`` order; a command of the wrong length or with a non-finite
value is dropped (as a ForwardCommandController drops it), with a warning.

Timing (parameter ``timing``):

- ``realtime``: a wall-clock timer at ``rate_hz``; each tick integrates the wall time elapsed
  since the plant's time (:mod:`mrfob_sim.plant_clock`), so the plant keeps wall time however
  late the timer fires. Over that interval the newest command is applied until
  ``command_timeout`` after its arrival (and, once the environment has been heard from, until
  ``environment_timeout`` after its newest state), then 0 N m, flagged ``command_timeout`` /
  ``environment_lost``: the cut falls where a watchdog would cut, on arrival time, whenever
  the callback runs. Commands and environment states stamped earlier than the newest one
  received (delayed) are dropped. Both inputs request a DDS liveliness lease
  (``liveliness_lease``, 15 ms): when a writer's process dies the cut falls as soon as the
  lease lapses (flagged the same, warned once), without waiting for the timeout; a late but
  live writer is left to the timeouts.
- ``lockstep``: the node owns ``/clock``. It publishes the state at t_k and ``/clock`` = t_k,
  then advances to t_(k+1) only once the controller's command for step k and every joint's
  environment state stamped t_(k+1) have arrived. Waiting longer than ``lockstep_resend``
  re-sends the state (a lost message costs time, never a different result); no command
  within ``lockstep_timeout`` (wall time) runs that period at zero torque, flagged — once a
  controller has been heard from; before its first command the run waits (start-up of the
  other processes must not change the result). No environment state t_(k+1) within
  ``lockstep_timeout`` flags ``environment_lost`` on the re-sent states (time stands still).
  ``duration`` > 0 ends the run at that simulation time: the node re-sends the last state
  until the controller has answered it (or ``lockstep_timeout`` passes), so that the last
  tick is never lost with the exiting process, then the process exits.
"""

from __future__ import annotations

import math
import time

from mrfob_control.interfaces import array_step, COMMAND_QOS
from mrfob_control.ros.diagnostics import Diagnostics, GapMeter, OK, RateMeter, Status, WARN
from mrfob_control.ros.parameters import add_named_validator, declare, descriptor, reason, \
    rejected
from mrfob_control.ros.runner import run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import (
    ns_from_stamp,
    NewestSample,
    publisher_qos,
    set_stamp,
    state_qos,
    StepClock,
    StepMailbox,
    with_liveliness,
)
from mrfob_control.ros.wire import create_fast_publisher, create_fast_subscription
from mrfob_control.schema import check_joint_names, joint_parameter
from mrfob_interfaces.msg import TorqueCommand
from mrfob_sim.plant_clock import PlantClock
from mrfob_sim.schemas import ACTUATOR_JOINT, actuator_schema
from mrfob_sim.sim_joint import SimJoint
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

# Settable parameters the node reads on each period.
_LIVE = ('command_timeout', 'environment_timeout', 'catch_up_limit', 'lockstep_resend',
         'lockstep_timeout')


class ActuatorNode(Node):
    """Publish each joint's ``actuator_state``, ``sim_ground_truth`` (and ``/clock``)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('actuator', **kwargs)
        base = actuator_schema(['joint1'])
        joints = self.declare_parameter('joints', base['joints'].default,
                                        descriptor(base['joints'])).value
        self.joint_names = check_joint_names(joints, reserved=base.names)
        self.schema = actuator_schema(self.joint_names)
        p = declare(self, self.schema)
        self.timing = p['timing']
        self.interface = p['interface']
        if self.interface == 'mrfob' and len(self.joint_names) != 1:
            msg = (f'interface mrfob drives one joint, got joints = {self.joint_names}; use '
                   'interface joint_state for several')
            raise ValueError(msg)
        for name in _LIVE:
            setattr(self, name, p[name])
        self.publish_ground_truth = p['publish_ground_truth']
        self.wait_for_subscribers = p['wait_for_subscribers']
        self.start_delay = p['start_delay']
        self.duration = p['duration']
        self.clock = StepClock.from_rate(p['rate_hz'])
        self.period = self.clock.period

        qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        lockstep = self.timing == 'lockstep'
        # Realtime: the inputs request a liveliness lease, so that a writer's dead process is
        # known within it (docs/reliability.md, "Liveliness"); lockstep waits for every input.
        self.liveliness_lease = 0.0 if lockstep else p['liveliness_lease']
        self.liveliness_losses = 0
        self._cmd_dead_ns = None  # wall time the command writer was known dead [ns]
        on_env = self._on_environment_lockstep if lockstep else self._on_environment_realtime
        env_qos = with_liveliness(qos, self.liveliness_lease)
        self.joints = [SimJoint(self, self.joint_names, j, self._joint_values(j),
                               p['coupling'], p['h'], env_qos, out_qos, on_env,
                               seed=p['noise.seed'] + i, events=self._liveliness_events(
                                   lambda info, j=j: self._on_environment_liveliness(j, info)))
                       for i, j in enumerate(self.joint_names)]
        on_cmd = self._on_command_lockstep if lockstep else self._on_command_realtime
        cmd_events = self._liveliness_events(self._on_command_liveliness)
        if self.interface == 'joint_state':
            self._joint_state_pub = self.create_publisher(JointState, 'joint_states', out_qos)
            self._joint_state = JointState(name=list(self.joint_names))
            self.create_subscription(
                Float64MultiArray, p['commands_topic'], on_cmd, qos if lockstep else
                with_liveliness(COMMAND_QOS, self.liveliness_lease), event_callbacks=cmd_events)
        else:
            self._joint_state_pub = None
            create_fast_subscription(self, TorqueCommand, 'tau_m_cmd', on_cmd,
                                     with_liveliness(qos, self.liveliness_lease),
                                     event_callbacks=cmd_events)
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.step = 0  # index k of the current sample t_k = k T
        self.finished = False  # the run is over: the process may exit
        self._at_end = False  # t_k = duration published; waiting for its command
        self._timed_out = False
        self._env_lost = False
        if lockstep:
            self._clock_pub = create_fast_publisher(self, Clock, '/clock', qos)
            self._clock_msg = Clock()
            self._env = StepMailbox()  # step index -> {joint: (q, q_dot)}
            self._cmd = StepMailbox()  # step index -> commanded tau_m per joint
            self._started = False
            self._ready_at = None
            self._controller_seen = False
            self._waiting_since = time.monotonic()
            self._last_sent = 0.0
            self.create_timer(min(self.lockstep_resend, self.lockstep_timeout) / 2,
                              self._watchdog)
        else:
            # Arrival times on this node's clock [ns] (system time in real time).
            self._cmd_in = NewestSample()  # commanded tau_m per joint
            self._cmd_in.value = (0.0,) * len(self.joints)
            # Realtime: the command in force at the plant's time, and the commands that
            # arrived since [(arrival ns, values)]: each applies from its arrival on.
            self._cmd_at_t0 = self._cmd_in.value
            self._cmd_arrivals: list[tuple[int, tuple[float, ...]]] = []
            self._loop_latency = math.nan  # of the newest command this period [s]
            self.plant_clock = PlantClock(p['h'], self.catch_up_limit)
            self._rate = RateMeter()
            self._command_gaps = GapMeter()
            self._environment_gaps = GapMeter()
            self._behind_warned = False
            self.create_timer(self.period, self._tick_realtime)
            Diagnostics(self, self._diagnostics)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        joints_text = '; '.join(f'{j.name}: {j.description}, tau_max {j.tau_max:g} N m'
                                for j in self.joints)
        self.get_logger().info(
            f'ready: {self.timing} at {p["rate_hz"]:g} Hz, interface {self.interface}, '
            f'{joints_text}, '
            + (f'command_timeout {self.command_timeout:g} s, environment_timeout '
               f'{self.environment_timeout:g} s, liveliness_lease '
               f'{self.liveliness_lease:g} s' if not lockstep else
               f'lockstep_timeout {self.lockstep_timeout:g} s'
               + (f', duration {self.duration:g} s' if self.duration else '')))

    # ---------------------------------------------------------------- parameters
    def _joint_values(self, joint: str) -> dict:
        return {s.name: self.get_parameter(joint_parameter(self.joint_names, joint, s.name))
                .value for s in ACTUATOR_JOINT}

    @property
    def tau_max(self) -> float:
        """The first joint's torque limit [N m] (the single-joint node's ``tau_max``)."""
        return self.joints[0].tau_max

    def _validate(self, parameters) -> SetParametersResult:
        return rejected(reason(self.schema, parameters))

    def _apply(self, parameters) -> None:
        for p in parameters:
            if p.name in _LIVE:
                setattr(self, p.name, p.value)
            if p.name == 'catch_up_limit' and self.timing == 'realtime':
                self.plant_clock.set_limit(p.value)
            for j in self.joints:
                if p.name == joint_parameter(self.joint_names, j.name, 'tau_max'):
                    j.tau_max = p.value

    # ---------------------------------------------------------------- liveliness
    def _liveliness_events(self, callback) -> SubscriptionEventCallbacks | None:
        return SubscriptionEventCallbacks(liveliness=callback) if self.liveliness_lease else None

    def _liveliness(self, info, dead_ns: int | None, what: str) -> int | None:
        """Return when the input's writers were known dead [ns], None while one is alive."""
        if info.alive_count > 0:
            return self._revived(dead_ns, what)
        if dead_ns is None:
            dead_ns = self.get_clock().now().nanoseconds
            self.liveliness_losses += 1
            self.get_logger().warn(
                f'{what}: no live writer (liveliness lease {self.liveliness_lease * 1e3:g} ms '
                'lapsed: its process died or stopped); applying 0 N m')
        return dead_ns

    def _revived(self, dead_ns: int | None, what: str) -> None:
        """Clear a dead mark: a writer is alive, or a new sample came after it was set.

        Also on data: under two CPU hogs one restart of the environment was never followed
        by its "alive" event (the loop stayed cut for 60 s with states coming); a dead
        process sends nothing, so a newer sample means a live writer. At worst the cut then
        falls back to the timeout, as without liveliness.
        """
        if dead_ns is not None:
            self.get_logger().info(f'{what}: a live writer again')
        return None

    def _on_command_liveliness(self, info) -> None:
        self._cmd_dead_ns = self._liveliness(info, self._cmd_dead_ns, 'command')

    def _on_environment_liveliness(self, name: str, info) -> None:
        joint = next(j for j in self.joints if j.name == name)
        joint.env_dead_ns = self._liveliness(info, joint.env_dead_ns, f'{name} environment')

    # ---------------------------------------------------------------- commands
    def _command_values(self, msg) -> tuple[float, ...] | None:
        """Return the per-joint torques of a command message, or None (dropped, warned)."""
        if self.interface == 'mrfob':
            return (msg.tau_m,)
        values = tuple(msg.data)
        if len(values) != len(self.joints):
            self.get_logger().warn(f'command with {len(values)} values for '
                                   f'{len(self.joints)} joints {self.joint_names}; dropped',
                                   throttle_duration_sec=1.0)
            return None
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warn(f'command {list(values)} is not finite; dropped',
                                   throttle_duration_sec=1.0)
            return None
        return values

    def _publish_joint_state(self, stamp_ns: int) -> None:
        if self._joint_state_pub is None:
            return
        js = self._joint_state
        set_stamp(js.header.stamp, stamp_ns)
        js.position = [j.last_state.theta for j in self.joints]
        js.velocity = [j.last_state.theta_dot for j in self.joints]
        js.effort = [j.last_state.tau_e for j in self.joints]
        self._joint_state_pub.publish(js)

    # ---------------------------------------------------------------- realtime
    def _on_command_realtime(self, msg) -> None:
        if self._cmd_dead_ns is not None and self.interface == 'mrfob' and \
                ns_from_stamp(msg.header.stamp) <= self._cmd_dead_ns:
            # Sent before its writer was known dead, taken after (it was queued): applying it
            # would undo the cut, and it says nothing of a live writer (Dec 21: likely how a
            # removed controller's queued command brought torque back for up to
            # command_timeout after the cut, once in a full test run).
            # Stamps and the mark are wall time: one host, or clocks synchronised to within
            # a restart (a restarted writer's are later; its alive event revives it anyway).
            return
        values = self._command_values(msg)
        if values is None:
            return
        now_ns = self.get_clock().now().nanoseconds
        self._command_gaps.arrive(now_ns)
        if self.interface == 'mrfob':
            # A delayed command (stamp older than the newest one) must not replace a newer
            # one: a burst of late messages would otherwise replay old torques.
            if not self._cmd_in.offer(msg.header.stamp, values, now_ns):
                return
            source = ns_from_stamp(msg.state_stamp)
            if source:
                self._loop_latency = (now_ns - source) * 1e-9
        else:  # no stamp: reliable and in order, the newest received is the newest sent
            self._cmd_in.value, self._cmd_in.arrival = values, now_ns
        self._cmd_arrivals.append((now_ns, self._cmd_in.value))
        if self._cmd_dead_ns is not None:
            self._cmd_dead_ns = self._revived(self._cmd_dead_ns, 'command')

    def _on_environment_realtime(self, joint: SimJoint, msg) -> None:
        now_ns = self.get_clock().now().nanoseconds
        self._environment_gaps.arrive(now_ns)  # of any joint: the node's watchdog view
        if joint.offer_environment(msg, now_ns) and joint.env_dead_ns is not None:
            joint.env_dead_ns = self._revived(joint.env_dead_ns, f'{joint.name} environment')

    def _tick_realtime(self) -> None:
        """Integrate the wall time elapsed since the plant's time; publish the states.

        The torque over that interval is each command from its arrival on (the one in force
        before it until then: a driver applies a command when it comes, not from the start of
        an interval this callback was late for), until command_timeout after the newest
        arrival (and, once the environment was heard from, until environment_timeout after its
        newest state), then 0 N m: the cut falls where a watchdog would cut, whenever this
        callback runs. The state's tau_m is the mean applied over the interval.
        """
        now_ns = self.get_clock().now().nanoseconds
        clock = self.plant_clock
        if not clock.started:
            clock.start(now_ns)
            return
        n = clock.due(now_ns)
        if n == 0:
            return
        t0, h_ns = clock.t_ns, clock.h_ns
        cut_cmd = self._cmd_in.arrival + self.command_timeout * 1e9
        if self._cmd_dead_ns is not None:  # its writer died: cut from when that was known
            cut_cmd = min(cut_cmd, self._cmd_dead_ns)
        # The flags say the whole interval ran at 0 N m (ActuatorState): the first interval
        # after a cut still applied the command up to the cut (its mean is tau_m).
        self._timed_out = cut_cmd <= t0
        any_lost = timed_out_env = False
        latency, self._loop_latency = self._loop_latency, math.nan
        # Step boundaries of the commands over [t0, t0 + n h]: (first step, values).
        pieces = [(0, self._cmd_at_t0)]
        for arrival, values in self._cmd_arrivals:
            k = min(n, max(0, math.ceil((arrival - t0) / h_ns)))
            if k == pieces[-1][0]:
                pieces[-1] = (k, values)
            else:
                pieces.append((k, values))
        self._cmd_arrivals.clear()
        self._cmd_at_t0 = self._cmd_in.value
        logger = self.get_logger()
        for j, joint in enumerate(self.joints):
            cut_env = (joint.env_in.arrival + self.environment_timeout * 1e9
                       if joint.env_in.received else math.inf)
            if joint.env_dead_ns is not None:
                cut_env = min(cut_env, joint.env_dead_ns)
            timed_out_env |= cut_env <= t0 and joint.env_dead_ns is None
            lost = cut_env <= t0
            any_lost |= lost
            cut = min(cut_cmd, cut_env)
            n_on = 0 if cut <= t0 else min(n, math.ceil((cut - t0) / h_ns))
            impulse = 0.0  # sum of tau over the steps [N m x steps]
            for i, (k, values) in enumerate(pieces):
                end = min(pieces[i + 1][0] if i + 1 < len(pieces) else n, n_on)
                tau = joint.clamp(values[j], logger) if end > k else 0.0
                if i == 0 or end > k:
                    q, q_dot = joint.partner(t0 + k * h_ns)
                if i == 0:
                    joint.publish_truth(self.publish_ground_truth, tau, q, t0)
                if end > k:
                    joint.sim.advance(tau, q, q_dot, end - k)
                    impulse += tau * (end - k)
            if not n_on:
                joint.saturated = False
            if n > n_on:
                q_cut, q_dot = joint.partner(t0 + n_on * h_ns)
                joint.sim.advance(0.0, q_cut, q_dot, n - n_on)
            joint.applied = impulse / n  # the mean torque over the interval
            q_end, _ = joint.partner(t0 + n * h_ns)
            state = joint.state_msg(t0 + n * h_ns, q_end, (self._timed_out, lost),
                                    joint.state_out)
            state.loop_latency = latency
            joint.state_pub.publish(state)
            joint.last_state = state
        clock.advance(n)
        self._env_lost = any_lost
        if timed_out_env:  # (a dead writer was warned about when it was known)
            self.get_logger().warn('no environment state for more than '
                                   f'{self.environment_timeout} s; applying 0 N m',
                                   throttle_duration_sec=1.0)
        self._publish_joint_state(clock.t_ns)
        self.step += 1
        self._rate.tick()

    def _diagnostics(self) -> list[Status]:
        rate, _, _ = self._rate.take()
        if not self.plant_clock.started:
            return [Status(WARN, 'plant', 'not started', {})]
        now_ns = self.get_clock().now().nanoseconds
        rtf, overruns = self.plant_clock.take(now_ns)
        command_gap = self._command_gaps.take(now_ns)
        environment_gap = self._environment_gaps.take(now_ns)
        values = {'states per second': rate, 'nominal rate [Hz]': 1.0 / self.period,
                  'longest command gap [s]': command_gap,
                  'longest command gap ever [s]': self._command_gaps.longest,
                  'longest environment gap [s]': environment_gap,
                  'longest environment gap ever [s]': self._environment_gaps.longest,
                  'real-time factor': rtf, 'overruns': overruns,
                  'overruns total': self.plant_clock.overruns,
                  'time lost [s]': self.plant_clock.lost_ns * 1e-9,
                  'most RK4 steps in one tick': self.plant_clock.max_steps,
                  'command timeout': self._timed_out, 'environment lost': self._env_lost,
                  'liveliness losses': self.liveliness_losses}
        if overruns:
            if not self._behind_warned:
                self.get_logger().warn(
                    f'the plant fell behind wall time: {overruns} tick(s) came more than '
                    f'catch_up_limit = {self.catch_up_limit} s late, '
                    f'{self.plant_clock.lost_ns * 1e-9:.3f} s lost so far; real-time factor '
                    f'{rtf:.3f} over the last second (reported once; see /diagnostics)')
                self._behind_warned = True
            return [Status(WARN, 'plant', f'fell behind wall time ({overruns} overruns)',
                           values)]
        level = WARN if self._timed_out or self._env_lost else OK
        message = ('command timeout: applying 0 N m' if self._timed_out else
                   'environment lost: applying 0 N m' if self._env_lost else 'running')
        return [Status(level, 'plant', message, values)]

    # ---------------------------------------------------------------- lockstep
    def _on_command_lockstep(self, msg) -> None:
        self._controller_seen = True
        values = self._command_values(msg)
        k = self.clock.step(msg.header.stamp) if self.interface == 'mrfob' else array_step(msg)
        if values is not None and k is not None and self._cmd.put(k, values, first=self.step):
            self._try_advance()

    def _on_environment_lockstep(self, joint: SimJoint, msg) -> None:
        k = self.clock.step(msg.header.stamp)
        if k < self.step:
            return
        slot = self._env.get(k)
        if slot is None:
            slot = {}
            self._env.put(k, slot, first=self.step)
        slot[joint.name] = (msg.q, msg.q_dot)
        if len(slot) == len(self.joints):
            self._maybe_start()
            self._try_advance()

    def _env_complete(self, k: int) -> bool:
        slot = self._env.get(k)
        return slot is not None and len(slot) == len(self.joints)

    def _publish_state(self) -> None:
        stamp_ns = self.clock.ns(self.step)
        env = self._env.get(self.step)
        for joint in self.joints:
            # Its own reused message: a re-send refills it from the same step.
            state = joint.state_msg(stamp_ns, env[joint.name][0],
                                    (self._timed_out, self._env_lost), joint.state_out)
            joint.state_pub.publish(state)
            joint.last_state = state
        self._publish_joint_state(stamp_ns)
        set_stamp(self._clock_msg.clock, stamp_ns)
        self._clock_pub.publish(self._clock_msg)
        self._last_sent = time.monotonic()

    def _maybe_start(self) -> None:
        """Start the run: environment states 0 in, enough subscribers, start delay over."""
        if self._started or not self._env_complete(0):
            return
        subscribers = min(j.state_pub.get_subscription_count() for j in self.joints)
        if subscribers < self.wait_for_subscribers:
            return
        now = time.monotonic()
        if self._ready_at is None:
            self._ready_at = now
        if now - self._ready_at < self.start_delay:
            return
        self._started = True
        self._publish_state()

    def _try_advance(self) -> None:
        k = self.step
        if self._at_end:
            # The controller answered the last state: it has it, and its last tick is out.
            self.finished = self.finished or k in self._cmd
            return
        if not self._started or not self._env_complete(k + 1) or k not in self._cmd:
            return
        self._timed_out = self._env_lost = False
        taus = self._cmd.get(k)
        self._step_lockstep([j.clamp(t, self.get_logger())
                             for j, t in zip(self.joints, taus, strict=True)])

    def _step_lockstep(self, taus) -> None:
        k = self.step
        env = self._env.get(k)
        for joint, tau in zip(self.joints, taus, strict=True):
            q, q_dot = env[joint.name]
            joint.publish_truth(self.publish_ground_truth, tau, q, self.clock.ns(k))
            joint.sim.step(tau, q, q_dot, self.period)
            joint.applied = tau
        self.step = k + 1
        self._env.pop(k)
        self._cmd.pop(k)
        self._waiting_since = time.monotonic()
        self._publish_state()
        if self.duration > 0.0 and self.step * self.period >= self.duration - 1e-9 * self.period:
            self._at_end = True

    def _watchdog(self) -> None:
        if not self._started:
            self._maybe_start()
            return
        if self.finished:
            return
        now = time.monotonic()
        waited = now - self._waiting_since
        t_k = self.step * self.period
        if self._at_end:
            # Exiting right after the last publish can lose that message (the writer goes
            # away before delivery) and with it the controller's last tick: re-send it.
            if waited > self.lockstep_timeout:
                self.get_logger().warn(
                    f'lockstep: no command for the last state t = {t_k:.4f} s '
                    f'within {self.lockstep_timeout} s; ending the run anyway')
                self.finished = True
            elif now - self._last_sent > self.lockstep_resend:
                self._publish_state()
            return
        if self._controller_seen and self.step not in self._cmd \
                and waited > self.lockstep_timeout and self._env_complete(self.step + 1):
            self.get_logger().warn(f'lockstep: no command for t = {t_k:.4f} s '
                                   f'within {self.lockstep_timeout} s; applying 0 N m')
            self._timed_out, self._env_lost = True, False
            for j in self.joints:
                j.saturated = False
            self._step_lockstep([0.0] * len(self.joints))
        elif now - self._last_sent > self.lockstep_resend:
            # No environment state t_(k+1) within lockstep_timeout: flag it on the re-sent
            # state; simulation time stands still until the environment answers.
            if not self._env_complete(self.step + 1) and waited > self.lockstep_timeout:
                if not self._env_lost:
                    self.get_logger().warn(
                        f'lockstep: no environment state for t = '
                        f'{(self.step + 1) * self.period:.4f} s within '
                        f'{self.lockstep_timeout} s; waiting (environment_lost)')
                self._env_lost = True
            self._publish_state()


def main(args=None) -> None:
    """Run the actuator node."""
    run_node(ActuatorNode, args)


if __name__ == '__main__':
    main()
