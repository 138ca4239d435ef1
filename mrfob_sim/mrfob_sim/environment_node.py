"""Virtual environment actuator (VEA) node: renders J_e q'' + d_e q' + k_e q = tau_e per joint.

The environment side of each joint's series spring: it integrates q, q' under the spring
torque k (theta - q) and publishes ``environment_state`` (``<joint>/environment_state`` with
more than one joint) with the J_e, d_e, k_e in force. J_e, d_e (or the damping ratio zeta), k_e
can be changed live with ``ros2 param set``; ``schedule_*`` arrays switch them at given times
(the paper switches from soft to stiff at 15 s). A live change replaces what is left of the
schedule.

Coupled in memory (:mod:`mrfob_sim.plant_link`: the actuator node runs in the same process),
the actuator's tick integrates this side too and the node only publishes its states; apart,
it integrates q, q' itself from the actuator's published theta, theta' (the split couplings of
:mod:`mrfob_sim.core.integrator`), on the timing of parameter ``timing``:

- ``realtime``: every period of wall time (:mod:`mrfob_control.ros.realtime`) it integrates the
  wall time elapsed since the environment's time (:mod:`mrfob_sim.plant_clock`) with the newest
  actuator state, and publishes: the environment keeps wall time, its schedule switches at
  wall times after its first state.
- ``lockstep`` (:mod:`mrfob_control.ros.lockstep`): each ``actuator_state`` at t_k is answered
  with the environment state at t_(k+1); a repeated state (the actuator re-sends when it waits
  too long) is answered with the same message again, so a lost message costs time, never a
  different result.
"""

from __future__ import annotations

import math
import time

from mrfob_control.ros.diagnostics import Diagnostics, OK, RateMeter, Status, WARN
from mrfob_control.ros.lockstep import LockstepDriver
from mrfob_control.ros.parameters import add_named_validator, declare, descriptor, reason, \
    rejected
from mrfob_control.ros.realtime import every
from mrfob_control.ros.runner import destroyed_on_failure, run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import (
    NewestSample,
    ns_from_stamp,
    publisher_qos,
    state_qos,
    StepClock,
)
from mrfob_control.ros.wire import codec_for, create_fast_publisher, create_fast_subscription
from mrfob_control.schema import check_joint_names, joint_parameter
from mrfob_interfaces.msg import ActuatorState, EnvironmentState
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_sim.core.integrator import COUPLING_SPLIT_EXTRAPOLATE, X_Q, X_Q_DOT
from mrfob_sim.core.plant import EnvironmentSim
from mrfob_sim.plant_clock import MAX_EXTRAPOLATION, PlantClock
from mrfob_sim.plant_link import PlantLink
from mrfob_sim.schemas import environment_schema, SCHEDULE
from mrfob_sim.sim_joint import topic
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node

_LIVE = ('J_e', 'k_e', 'd_e', 'zeta', 'damping')
_PACK = codec_for(EnvironmentState).stamped_packer()


class _EnvJoint:
    """The environment of one joint: its simulator, its topics, its partner's newest state."""

    def __init__(self, name: str, sim: EnvironmentSim) -> None:
        self.name = name
        self.sim = sim
        self.pub = None
        self.sub = None  # apart: the partner's state subscription
        self.theta = NewestSample()  # realtime, apart: newest (theta, theta_dot, stamp [ns])
        self.theta.value = (0.0, 0.0, None)
        self.driver: LockstepDriver | None = None  # lockstep, apart
        self.reply = b''  # the last state published [CDR bytes]

    def state(self, stamp_ns: int, period: float) -> bytes:
        """Return the CDR bytes of this joint's environment state at ``stamp_ns``."""
        x = self.sim.x
        active = self.sim.active(period)
        return _PACK(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000, float(x[X_Q]),
                     float(x[X_Q_DOT]), active.J_e, active.damping, active.k_e)

    def publish(self, stamp_ns: int, period: float) -> bytes:
        """Publish the state at ``stamp_ns``; return its bytes."""
        self.reply = self.state(stamp_ns, period)
        self.pub.publisher.publish(self.reply)
        return self.reply


class EnvironmentNode(Node):
    """Publish each joint's ``environment_state``; apart, subscribe its ``actuator_state``."""

    @destroyed_on_failure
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
        self.h = p['h']
        self.coupling_name = p['coupling']
        # The split simulators' coupling: monolithic integrates both sides in the actuator's
        # kernel, which needs them linked (_unlinked_monolithic refuses to run apart).
        split = 'split_extrapolate' if self.coupling_name == 'monolithic' else self.coupling_name
        self.joints = [_EnvJoint(j, EnvironmentSim(p[self._name(j, 'k')], self._schedule(j),
                                                   coupling=split, h=self.h))
                       for j in self.joint_names]
        self._qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        lockstep = self.timing == 'lockstep'
        for joint in self.joints:
            joint.pub = create_fast_publisher(
                self, EnvironmentState, topic(self.joint_names, joint.name, 'environment_state'),
                out_qos)
        self.plant = None  # the actuator node when coupled in memory
        self._announce = self._task = None
        self._warned_monolithic = False
        self._rate = RateMeter()
        if not lockstep:
            self.plant_clock = PlantClock(self.h, p['catch_up_limit'])
            self._behind_warned = False
            Diagnostics(self, self._diagnostics)
        self._apart()
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.get_logger().info(f'ready: {self.timing} at {p["rate_hz"]:g} Hz, '
                               + ' | '.join(self._describe(j) for j in self.joints))
        self._link = PlantLink.join(self, 'environment')

    def _describe(self, joint: _EnvJoint) -> str:
        env = joint.sim.environment
        first = env.params[0]
        switches = ', '.join(f'{t:g} s -> J_e {e.J_e:g}, k_e {e.k_e:g}'
                             for t, e in zip(env.times[1:], env.params[1:], strict=True))
        return (f'{joint.name + ": " if len(self.joints) > 1 else ""}J_e {first.J_e:g} kg m^2, '
                f'd_e {first.damping:g} N m s/rad, k_e {first.k_e:g} N m/rad'
                + (f'; switches: {switches}' if switches else ''))

    @property
    def sim(self) -> EnvironmentSim:
        """The first joint's environment simulator (the single-joint node's)."""
        return self.joints[0].sim

    def destroy_node(self) -> None:
        """Leave the plant link (the actuator goes back to the topics), then destroy."""
        self._link.leave(self)
        self._stop_apart()
        super().destroy_node()

    # ---------------------------------------------------------------- coupling
    def _apart(self) -> None:
        """Integrate this side from the actuator's states over topics (not linked)."""
        lockstep = self.timing == 'lockstep'
        for joint in self.joints:
            joint.sub = create_fast_subscription(
                self, ActuatorState, topic(self.joint_names, joint.name, 'actuator_state'),
                (lambda msg, j=joint: self._on_actuator_lockstep(j, msg)) if lockstep else
                (lambda msg, j=joint: self._on_actuator_realtime(j, msg)), self._qos)
            if lockstep:
                joint.driver = LockstepDriver(
                    ('state',), lambda k, inputs, j=joint: self._step_lockstep(j, k, inputs),
                    lambda _name, _msg, reply, j=joint: j.pub.publisher.publish(reply))
        if lockstep:
            # Announce the initial states until the actuator starts the run.
            for joint in self.joints:
                joint.reply = joint.state(0, self.period)
            self._announce = self.create_timer(0.05, self._announce_initial)
        else:
            self._task = every(self, self.period, self._tick_realtime)

    def _stop_apart(self) -> None:
        for joint in self.joints:
            if joint.sub is not None:
                self.destroy_subscription(joint.sub)
                joint.sub = None
        if self._announce is not None:
            self.destroy_timer(self._announce)
            self._announce = None
        if self._task is not None:
            self._task.cancel()
            self._task = None

    def on_linked(self, actuator, rows: dict) -> None:
        """Let the actuator integrate this side from now on: share its state rows."""
        self._stop_apart()
        for joint in self.joints:
            row = rows[joint.name]
            row[X_Q], row[X_Q_DOT] = joint.sim.x[X_Q], joint.sim.x[X_Q_DOT]
            joint.sim.x = row
        self.plant = actuator

    def on_unlinked(self) -> None:
        """Integrate this side from topics again (the actuator is gone)."""
        for joint in self.joints:
            joint.sim.x = joint.sim.x.copy()
        self.plant = None
        self._apart()

    def span_params(self, index: int, span: float):
        """Linked: [J_e, d_e, k_e] of joint ``index`` over the next ``span`` [s]."""
        return self.joints[index].sim.params_over(span)

    def advanced(self, span: float, stamp_ns: int | None) -> None:
        """Linked: the actuator integrated ``span`` [s]; publish the states at ``stamp_ns``."""
        for joint in self.joints:
            joint.sim.t += span
            if stamp_ns is not None:
                joint.publish(stamp_ns, self.period)
        self._rate.tick()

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

    # ---------------------------------------------------------------- apart
    def _announce_initial(self) -> None:
        for joint in self.joints:
            joint.pub.publisher.publish(joint.reply)

    def _on_actuator_realtime(self, joint: _EnvJoint, msg: ActuatorState) -> None:
        # A delayed state (older stamp than the newest) must not replace a newer one.
        joint.theta.offer(msg.header.stamp,
                          (msg.theta, msg.theta_dot, ns_from_stamp(msg.header.stamp)),
                          time.monotonic())

    def _on_actuator_lockstep(self, joint: _EnvJoint, msg: ActuatorState) -> None:
        k = self.clock.step(msg.header.stamp)
        if k > joint.driver.next_step:
            self.get_logger().warn(f'lockstep: got actuator state for step {k}, expected '
                                   f'{joint.driver.next_step}; ignored')
            return
        joint.driver.offer('state', k, msg)

    def _step_lockstep(self, joint: _EnvJoint, k: int, inputs: dict) -> bytes:
        if self._announce is not None:
            self.destroy_timer(self._announce)
            self._announce = None
        if self._unlinked_monolithic():
            return joint.reply
        msg = inputs['state']
        joint.sim.step(msg.theta, msg.theta_dot, self.period)
        return joint.publish(self.clock.ns(k + 1), self.period)

    def _unlinked_monolithic(self) -> bool:
        if self.coupling_name != 'monolithic':
            return False
        if not self._warned_monolithic:
            self._warned_monolithic = True
            self.get_logger().error(
                'coupling monolithic integrates both sides of the spring in one process: start '
                'the actuator and environment nodes in one (ros2 run mrfob_tools bringup) or '
                'set coupling to a split one; not integrating')
        return True

    def _tick_realtime(self) -> None:
        """Integrate the wall time elapsed since the environment's time; publish the states."""
        now_ns = time.time_ns()
        clock = self.plant_clock
        if not clock.started:
            clock.start(now_ns)
            for joint in self.joints:
                joint.publish(now_ns, self.period)
            return
        n = clock.due(now_ns)
        if n == 0 or self._unlinked_monolithic():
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
            joint.publish(clock.t_ns, self.period)

    def _diagnostics(self) -> list[Status]:
        rate, _, _ = self._rate.take()
        values = {'states per second': rate, 'nominal rate [Hz]': 1.0 / self.period,
                  'coupled in memory': self.plant is not None}
        for joint in self.joints:
            active = joint.sim.active(self.period)
            values.update({f'{joint.name} time [s]': joint.sim.t,
                           f'{joint.name} J_e [kg m^2]': active.J_e,
                           f'{joint.name} d_e [N m s/rad]': active.damping,
                           f'{joint.name} k_e [N m/rad]': active.k_e})
        if self.plant is not None:
            return [Status(OK, 'environment', f'running (coupled in memory with '
                           f'{self.plant.get_fully_qualified_name()})', values)]
        if not self.plant_clock.started:
            return [Status(WARN, 'environment', 'not started', values)]
        rtf, overruns = self.plant_clock.take(time.time_ns())
        values.update({'real-time factor': rtf, 'overruns': overruns,
                       'overruns total': self.plant_clock.overruns,
                       'time lost [s]': self.plant_clock.lost_ns * 1e-9})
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
