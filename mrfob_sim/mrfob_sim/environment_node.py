"""Virtual environment actuator (VEA) node: renders J_e q'' + d_e q' + k_e q = tau_e.

The environment side of the series spring: it integrates q, q' from the actuator's published
theta, theta' (the split coupling of :mod:`mrfob_sim.core.integrator`: each side forms the
spring torque k (theta - q) from its partner's value at the start of the period) and publishes
``environment_state`` with the J_e, d_e, k_e in force. J_e, d_e (or the damping ratio zeta),
k_e can be changed live with ``ros2 param set``; ``schedule_*`` arrays switch them at given
times (the paper switches from soft to stiff at 15 s). A live change replaces what is left of
the schedule.

Timing (parameter ``timing``):

- ``realtime``: a wall-clock timer at ``rate_hz`` steps one period with the newest actuator
  state and publishes.
- ``lockstep``: event driven. Each ``actuator_state`` at t_k is answered with the environment
  state at t_(k+1); a repeated state (the actuator re-sends when it waits too long) is answered
  with the same message again, so a lost message costs time, never a different result.
"""

from __future__ import annotations

import math
import time

from mrfob_control.ros.diagnostics import Diagnostics, OK, RateMeter, Status, WARN
from mrfob_control.ros.parameters import add_named_validator, declare, reason, rejected
from mrfob_control.ros.runner import run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import (
    publisher_qos,
    LastReply,
    NewestSample,
    ns_from_stamp,
    set_stamp,
    state_qos,
    StepClock,
)
from mrfob_interfaces.msg import ActuatorState, EnvironmentState
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_sim.core.integrator import COUPLING_SPLIT_EXTRAPOLATE, X_Q, X_Q_DOT
from mrfob_sim.core.plant import EnvironmentSim
from mrfob_sim.plant_clock import MAX_EXTRAPOLATION, PlantClock
from mrfob_sim.schemas import ENVIRONMENT, SCHEDULE
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node

_LIVE = ('J_e', 'k_e', 'd_e', 'zeta', 'damping')


class EnvironmentNode(Node):
    """Publish ``environment_state``; subscribe ``actuator_state`` (see module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('environment', **kwargs)
        p = declare(self, ENVIRONMENT)
        self.timing = p['timing']
        self.clock = StepClock.from_rate(p['rate_hz'])
        self.period = self.clock.period
        self.sim = EnvironmentSim(p['k'], self._schedule(), coupling=p['coupling'], h=p['h'])
        self._theta = NewestSample()  # realtime: newest (theta, theta_dot, stamp [ns])
        self._theta.value = (0.0, 0.0, None)
        self._next = 0  # lockstep: index of the next actuator state expected
        self._last = LastReply()  # lockstep: the state answering actuator state _next - 1
        self._initial = self._state_msg(0)
        self._out = EnvironmentState()  # realtime: reused (publish() serializes at once)

        qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        self._pub = self.create_publisher(EnvironmentState, 'environment_state', out_qos)
        self._announce = None
        if self.timing == 'lockstep':
            self.create_subscription(ActuatorState, 'actuator_state', self._on_actuator_lockstep,
                                     qos)
            # Announce the initial state until the actuator starts the run.
            self._announce = self.create_timer(0.05, lambda: self._pub.publish(self._initial))
        else:
            self.create_subscription(ActuatorState, 'actuator_state', self._on_actuator_realtime,
                                     qos)
            self.plant_clock = PlantClock(p['h'], p['catch_up_limit'])
            self._rate = RateMeter()
            self._behind_warned = False
            self.create_timer(self.period, self._tick_realtime)
            Diagnostics(self, self._diagnostics)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        env = self.sim.environment
        first = env.params[0]
        switches = ', '.join(f'{t:g} s -> J_e {e.J_e:g}, k_e {e.k_e:g}'
                             for t, e in zip(env.times[1:], env.params[1:], strict=True))
        self.get_logger().info(
            f'ready: {self.timing} at {p["rate_hz"]:g} Hz, J_e {first.J_e:g} kg m^2, d_e '
            f'{first.damping:g} N m s/rad, k_e {first.k_e:g} N m/rad'
            + (f'; switches: {switches}' if switches else ''))

    # ---------------------------------------------------------------- parameters
    def _live_params(self, changes: dict | None = None) -> EnvironmentParams:
        values = {n: self.get_parameter(n).value for n in _LIVE}
        values.update(changes or {})
        if values['damping'] == 'zeta':
            return EnvironmentParams(J_e=values['J_e'], k_e=values['k_e'], zeta=values['zeta'])
        return EnvironmentParams(J_e=values['J_e'], k_e=values['k_e'], d_e=values['d_e'])

    def _array(self, name: str) -> list[float]:
        try:
            return list(self.get_parameter(name).value or [])
        except ParameterUninitializedException:  # declared without a value: empty schedule
            return []

    def _schedule(self) -> EnvironmentSchedule:
        """Build the initial environment plus the switches of the schedule_* arrays."""
        arrays = {n: self._array(n) for n in SCHEDULE}
        damping = self.get_parameter('damping').value
        needed = ['schedule_J_e', 'schedule_k_e',
                  'schedule_zeta' if damping == 'zeta' else 'schedule_d_e']
        n = len(arrays['schedule_t'])
        for name in needed:
            if len(arrays[name]) != n:
                msg = (f'{name} has {len(arrays[name])} entries but schedule_t has {n} '
                       f'(damping = {damping})')
                raise ValueError(msg)
        times, params = [0.0], [self._live_params()]
        for i in range(n):
            extra = ({'zeta': arrays['schedule_zeta'][i]} if damping == 'zeta'
                     else {'d_e': arrays['schedule_d_e'][i]})
            times.append(float(arrays['schedule_t'][i]))
            params.append(EnvironmentParams(J_e=arrays['schedule_J_e'][i],
                                            k_e=arrays['schedule_k_e'][i], **extra))
        return EnvironmentSchedule(tuple(times), tuple(params))

    def _validate(self, parameters) -> SetParametersResult:
        why = reason(ENVIRONMENT, parameters)
        if why:
            return rejected(why)
        changes = {p.name: p.value for p in parameters if p.name in _LIVE}
        if changes:
            try:
                self._live_params(changes)
            except ValueError as exc:
                return rejected(f'invalid environment: {exc}')
        return rejected(None)

    def _apply(self, parameters) -> None:
        for p in parameters:
            if p.name == 'catch_up_limit' and self.timing == 'realtime':
                self.plant_clock.set_limit(p.value)
        if any(p.name in _LIVE for p in parameters):
            self.sim.set_environment(self._live_params())
            active = self.sim.active(self.period)
            self.get_logger().info(
                f'environment from t = {self.sim.t:.4f} s: J_e = {active.J_e} kg m^2, '
                f'd_e = {active.damping:.6g} N m s/rad, k_e = {active.k_e} N m/rad')

    # ---------------------------------------------------------------- stepping
    def _state_msg(self, stamp_ns: int, msg: EnvironmentState | None = None
                   ) -> EnvironmentState:
        """Fill ``msg`` (a new one if None: lockstep keeps its replies) at ``stamp_ns``."""
        x = self.sim.x
        active = self.sim.active(self.period)
        msg = EnvironmentState() if msg is None else msg
        set_stamp(msg.header.stamp, stamp_ns)
        msg.q, msg.q_dot = float(x[X_Q]), float(x[X_Q_DOT])
        msg.j_e, msg.d_e, msg.k_e = active.J_e, active.damping, active.k_e
        return msg

    def _on_actuator_realtime(self, msg: ActuatorState) -> None:
        # A delayed state (older stamp than the newest) must not replace a newer one.
        self._theta.offer(msg.header.stamp,
                          (msg.theta, msg.theta_dot, ns_from_stamp(msg.header.stamp)),
                          time.monotonic())

    def _on_actuator_lockstep(self, msg: ActuatorState) -> None:
        k = self.clock.step(msg.header.stamp)
        if self._last.is_repeat(k):  # a re-sent state: answer with the same message
            self._pub.publish(self._last.reply)
            return
        if k != self._next:
            self.get_logger().warn(f'lockstep: got actuator state for step {k}, expected '
                                   f'{self._next}; ignored')
            return
        if self._announce is not None:
            self.destroy_timer(self._announce)
            self._announce = None
        self.sim.step(msg.theta, msg.theta_dot, self.period)
        self._next += 1
        self._last.set(k, self._state_msg(self.clock.ns(self._next)))
        self._pub.publish(self._last.reply)

    def _tick_realtime(self) -> None:
        """Integrate the wall time elapsed since the environment's time; publish the state."""
        now_ns = self.get_clock().now().nanoseconds
        clock = self.plant_clock
        if not clock.started:
            clock.start(now_ns)
            self._pub.publish(self._state_msg(now_ns))
            return
        theta, theta_dot, stamp_ns = self._theta.value
        if not (math.isfinite(theta) and math.isfinite(theta_dot)):
            self.get_logger().error('actuator state is not finite; holding the environment',
                                    throttle_duration_sec=1.0)
            return
        n = clock.due(now_ns)
        if n == 0:
            return
        if stamp_ns is not None and self.sim.coupling == COUPLING_SPLIT_EXTRAPOLATE:
            # theta runs on at theta_dot from its stamp (at most MAX_EXTRAPOLATION).
            theta += theta_dot * min(max(clock.t_ns - stamp_ns, 0) * 1e-9, MAX_EXTRAPOLATION)
        self.sim.advance(theta, theta_dot, n)
        clock.advance(n)
        self._rate.tick()
        self._pub.publish(self._state_msg(clock.t_ns, self._out))

    def _diagnostics(self) -> list[Status]:
        rate, _, _ = self._rate.take()
        if not self.plant_clock.started:
            return [Status(WARN, 'environment', 'not started', {})]
        rtf, overruns = self.plant_clock.take(self.get_clock().now().nanoseconds)
        active = self.sim.active(self.period)
        values = {'states per second': rate, 'nominal rate [Hz]': 1.0 / self.period,
                  'real-time factor': rtf, 'overruns': overruns,
                  'overruns total': self.plant_clock.overruns,
                  'time lost [s]': self.plant_clock.lost_ns * 1e-9,
                  'environment time [s]': self.sim.t, 'J_e [kg m^2]': active.J_e,
                  'd_e [N m s/rad]': active.damping, 'k_e [N m/rad]': active.k_e}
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
