"""Virtual environment actuator (VEA) node: renders J_e q'' + d_e q' + k_e q = tau_e per joint.

The environment side of each joint's series spring: it integrates q, q' from the actuator's
published theta, theta' (the split coupling of :mod:`mrfob_sim.core.integrator`: each side
forms the spring torque k (theta - q) from its partner's value at the start of the period) and
publishes ``environment_state`` (``<joint>/environment_state`` with more than one joint) with
the J_e, d_e, k_e in force. J_e, d_e (or the damping ratio zeta), k_e can be changed live with
``ros2 param set``; ``schedule_*`` arrays switch them at given times (the paper switches from
soft to stiff at 15 s). A live change replaces what is left of the schedule.

Timing (parameter ``timing``):

- ``realtime``: a wall-clock timer at ``rate_hz`` integrates the wall time elapsed since the
  environment's time (:mod:`mrfob_sim.plant_clock`) with the newest actuator state, and
  publishes: the environment keeps wall time, its schedule switches at wall times after its
  first state.
- ``lockstep``: event driven. Each ``actuator_state`` at t_k is answered with the environment
  state at t_(k+1); a repeated state (the actuator re-sends when it waits too long) is answered
  with the same message again, so a lost message costs time, never a different result.
"""

from __future__ import annotations

import math
import time

from mrfob_control.ros.diagnostics import Diagnostics, OK, RateMeter, Status, WARN
from mrfob_control.ros.parameters import add_named_validator, declare, descriptor, reason, \
    rejected
from mrfob_control.ros.runner import run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import (
    LastReply,
    NewestSample,
    ns_from_stamp,
    publisher_qos,
    set_stamp,
    state_qos,
    StepClock,
    with_liveliness,
)
from mrfob_control.ros.wire import create_fast_publisher, create_fast_subscription
from mrfob_control.schema import check_joint_names, joint_parameter
from mrfob_interfaces.msg import ActuatorState, EnvironmentState
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_sim.core.integrator import COUPLING_SPLIT_EXTRAPOLATE, X_Q, X_Q_DOT
from mrfob_sim.core.plant import EnvironmentSim
from mrfob_sim.plant_clock import MAX_EXTRAPOLATION, PlantClock
from mrfob_sim.schemas import environment_schema, SCHEDULE
from mrfob_sim.sim_joint import topic
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node

_LIVE = ('J_e', 'k_e', 'd_e', 'zeta', 'damping')


class _EnvJoint:
    """The environment of one joint: its simulator, its topics, its partner's newest state."""

    def __init__(self, name: str, sim: EnvironmentSim) -> None:
        self.name = name
        self.sim = sim
        self.pub = None
        self.theta = NewestSample()  # realtime: newest (theta, theta_dot, stamp [ns])
        self.theta.value = (0.0, 0.0, None)
        self.next = 0  # lockstep: index of the next actuator state expected
        self.last = LastReply()  # lockstep: the state answering actuator state next - 1
        self.out = EnvironmentState()  # reused (publish() serializes at once)
        self.initial = None


class EnvironmentNode(Node):
    """Publish each joint's ``environment_state``; subscribe its ``actuator_state``."""

    def __init__(self, **kwargs) -> None:
        super().__init__('environment', **kwargs)
        base = environment_schema(['joint1'])
        joints = self.declare_parameter('joints', base['joints'].default,
                                        descriptor(base['joints'])).value
        self.joint_names = check_joint_names(joints, reserved=base.names)
        self.schema = environment_schema(self.joint_names)
        p = declare(self, self.schema)
        self.timing = p['timing']
        self.clock = StepClock.from_rate(p['rate_hz'])
        self.period = self.clock.period
        self.joints = [
            _EnvJoint(j, EnvironmentSim(p[self._name(j, 'k')], self._schedule(j),
                                        coupling=p['coupling'], h=p['h']))
            for j in self.joint_names]
        qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        lockstep = self.timing == 'lockstep'
        for joint in self.joints:
            joint.initial = self._state_msg(joint, 0)
            joint.pub = create_fast_publisher(
                self, EnvironmentState, topic(self.joint_names, joint.name, 'environment_state'),
                out_qos if lockstep else with_liveliness(out_qos, p['liveliness_lease']))
            create_fast_subscription(
                self, ActuatorState, topic(self.joint_names, joint.name, 'actuator_state'),
                (lambda msg, j=joint: self._on_actuator_lockstep(j, msg)) if lockstep else
                (lambda msg, j=joint: self._on_actuator_realtime(j, msg)), qos)
        self._announce = None
        if lockstep:
            # Announce the initial states until the actuator starts the run.
            self._announce = self.create_timer(0.05, self._announce_initial)
        else:
            self.plant_clock = PlantClock(p['h'], p['catch_up_limit'])
            self._rate = RateMeter()
            self._behind_warned = False
            self.create_timer(self.period, self._tick_realtime)
            Diagnostics(self, self._diagnostics)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        parts = []
        for joint in self.joints:
            env = joint.sim.environment
            first = env.params[0]
            switches = ', '.join(f'{t:g} s -> J_e {e.J_e:g}, k_e {e.k_e:g}'
                                 for t, e in zip(env.times[1:], env.params[1:], strict=True))
            parts.append(f'{joint.name + ": " if len(self.joints) > 1 else ""}J_e '
                         f'{first.J_e:g} kg m^2, d_e {first.damping:g} N m s/rad, k_e '
                         f'{first.k_e:g} N m/rad' + (f'; switches: {switches}' if switches
                                                     else ''))
        self.get_logger().info(f'ready: {self.timing} at {p["rate_hz"]:g} Hz, '
                               + ' | '.join(parts))

    @property
    def sim(self) -> EnvironmentSim:
        """The first joint's environment simulator (the single-joint node's)."""
        return self.joints[0].sim

    # ---------------------------------------------------------------- parameters
    def _name(self, joint: str, name: str) -> str:
        return joint_parameter(self.joint_names, joint, name)

    def _live_params(self, joint: str, changes: dict | None = None) -> EnvironmentParams:
        values = {n: self.get_parameter(self._name(joint, n)).value for n in _LIVE}
        values.update({n: changes[self._name(joint, n)] for n in _LIVE
                       if changes and self._name(joint, n) in changes})
        if values['damping'] == 'zeta':
            return EnvironmentParams(J_e=values['J_e'], k_e=values['k_e'], zeta=values['zeta'])
        return EnvironmentParams(J_e=values['J_e'], k_e=values['k_e'], d_e=values['d_e'])

    def _array(self, name: str) -> list[float]:
        try:
            return list(self.get_parameter(name).value or [])
        except ParameterUninitializedException:  # declared without a value: empty schedule
            return []

    def _schedule(self, joint: str) -> EnvironmentSchedule:
        """Build the initial environment plus the switches of the joint's schedule_* arrays."""
        arrays = {n: self._array(self._name(joint, n)) for n in SCHEDULE}
        damping = self.get_parameter(self._name(joint, 'damping')).value
        needed = ['schedule_J_e', 'schedule_k_e',
                  'schedule_zeta' if damping == 'zeta' else 'schedule_d_e']
        n = len(arrays['schedule_t'])
        for name in needed:
            if len(arrays[name]) != n:
                msg = (f'{self._name(joint, name)} has {len(arrays[name])} entries but '
                       f'{self._name(joint, "schedule_t")} has {n} (damping = {damping})')
                raise ValueError(msg)
        times, params = [0.0], [self._live_params(joint)]
        for i in range(n):
            extra = ({'zeta': arrays['schedule_zeta'][i]} if damping == 'zeta'
                     else {'d_e': arrays['schedule_d_e'][i]})
            times.append(float(arrays['schedule_t'][i]))
            params.append(EnvironmentParams(J_e=arrays['schedule_J_e'][i],
                                            k_e=arrays['schedule_k_e'][i], **extra))
        return EnvironmentSchedule(tuple(times), tuple(params))

    def _validate(self, parameters) -> SetParametersResult:
        why = reason(self.schema, parameters)
        if why:
            return rejected(why)
        changes = {p.name: p.value for p in parameters}
        for joint in self.joint_names:
            if any(self._name(joint, n) in changes for n in _LIVE):
                try:
                    self._live_params(joint, changes)
                except ValueError as exc:
                    return rejected(f'invalid environment: {exc}')
        return rejected(None)

    def _apply(self, parameters) -> None:
        names = {p.name for p in parameters}
        for p in parameters:
            if p.name == 'catch_up_limit' and self.timing == 'realtime':
                self.plant_clock.set_limit(p.value)
        for joint in self.joints:
            if names & {self._name(joint.name, n) for n in _LIVE}:
                joint.sim.set_environment(self._live_params(joint.name))
                active = joint.sim.active(self.period)
                self.get_logger().info(
                    f'{joint.name + ": " if len(self.joints) > 1 else ""}environment from '
                    f't = {joint.sim.t:.4f} s: J_e = {active.J_e} kg m^2, d_e = '
                    f'{active.damping:.6g} N m s/rad, k_e = {active.k_e} N m/rad')

    # ---------------------------------------------------------------- stepping
    def _state_msg(self, joint: _EnvJoint, stamp_ns: int, msg: EnvironmentState | None = None
                   ) -> EnvironmentState:
        """Fill ``msg`` (a new one if None) at ``stamp_ns``."""
        x = joint.sim.x
        active = joint.sim.active(self.period)
        msg = EnvironmentState() if msg is None else msg
        set_stamp(msg.header.stamp, stamp_ns)
        msg.q, msg.q_dot = float(x[X_Q]), float(x[X_Q_DOT])
        msg.j_e, msg.d_e, msg.k_e = active.J_e, active.damping, active.k_e
        return msg

    def _announce_initial(self) -> None:
        for joint in self.joints:
            joint.pub.publish(joint.initial)

    def _on_actuator_realtime(self, joint: _EnvJoint, msg: ActuatorState) -> None:
        # A delayed state (older stamp than the newest) must not replace a newer one.
        joint.theta.offer(msg.header.stamp,
                          (msg.theta, msg.theta_dot, ns_from_stamp(msg.header.stamp)),
                          time.monotonic())

    def _on_actuator_lockstep(self, joint: _EnvJoint, msg: ActuatorState) -> None:
        k = self.clock.step(msg.header.stamp)
        if joint.last.is_repeat(k):  # a re-sent state: answer with the same message
            joint.pub.publish(joint.last.reply)
            return
        if k != joint.next:
            self.get_logger().warn(f'lockstep: got actuator state for step {k}, expected '
                                   f'{joint.next}; ignored')
            return
        if self._announce is not None:
            self.destroy_timer(self._announce)
            self._announce = None
        joint.sim.step(msg.theta, msg.theta_dot, self.period)
        joint.next += 1
        # joint.out is reused: only the last step's reply is ever re-sent
        joint.last.set(k, self._state_msg(joint, self.clock.ns(joint.next), joint.out))
        joint.pub.publish(joint.last.reply)

    def _tick_realtime(self) -> None:
        """Integrate the wall time elapsed since the environment's time; publish the states."""
        now_ns = self.get_clock().now().nanoseconds
        clock = self.plant_clock
        if not clock.started:
            clock.start(now_ns)
            for joint in self.joints:
                joint.pub.publish(self._state_msg(joint, now_ns, joint.out))
            return
        n = clock.due(now_ns)
        if n == 0:
            return
        for joint in self.joints:
            theta, theta_dot, stamp_ns = joint.theta.value
            if not (math.isfinite(theta) and math.isfinite(theta_dot)):
                self.get_logger().error(f'{joint.name}: actuator state is not finite; holding '
                                        'the environment', throttle_duration_sec=1.0)
                continue
            if stamp_ns is not None and joint.sim.coupling == COUPLING_SPLIT_EXTRAPOLATE:
                # theta runs on at theta_dot from its stamp (at most MAX_EXTRAPOLATION).
                theta += theta_dot * min(max(clock.t_ns - stamp_ns, 0) * 1e-9,
                                         MAX_EXTRAPOLATION)
            joint.sim.advance(theta, theta_dot, n)
        clock.advance(n)
        self._rate.tick()
        for joint in self.joints:
            joint.pub.publish(self._state_msg(joint, clock.t_ns, joint.out))

    def _diagnostics(self) -> list[Status]:
        rate, _, _ = self._rate.take()
        if not self.plant_clock.started:
            return [Status(WARN, 'environment', 'not started', {})]
        rtf, overruns = self.plant_clock.take(self.get_clock().now().nanoseconds)
        values = {'states per second': rate, 'nominal rate [Hz]': 1.0 / self.period,
                  'real-time factor': rtf, 'overruns': overruns,
                  'overruns total': self.plant_clock.overruns,
                  'time lost [s]': self.plant_clock.lost_ns * 1e-9}
        for joint in self.joints:
            active = joint.sim.active(self.period)
            values.update({f'{joint.name} time [s]': joint.sim.t,
                           f'{joint.name} J_e [kg m^2]': active.J_e,
                           f'{joint.name} d_e [N m s/rad]': active.damping,
                           f'{joint.name} k_e [N m/rad]': active.k_e})
        if overruns:
            if not self._behind_warned:
                self.get_logger().warn(
                    f'the environment fell behind wall time: {overruns} tick(s) came more '
                    f'than catch_up_limit late, {self.plant_clock.lost_ns * 1e-9:.3f} s lost '
                    f'so far; real-time factor {rtf:.3f} over the last second (reported once; '
                    'see /diagnostics)')
                self._behind_warned = True
            return [Status(WARN, 'environment', f'fell behind wall time ({overruns} overruns)',
                           values)]
        return [Status(OK, 'environment', 'running', values)]


def main(args=None) -> None:
    """Run the environment node."""
    run_node(EnvironmentNode, args)


if __name__ == '__main__':
    main()
