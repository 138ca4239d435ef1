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

from mrfob_interfaces.msg import ActuatorState, EnvironmentState
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_sim.core.integrator import COUPLINGS, DEFAULT_DT
from mrfob_sim.core.plant import EnvironmentSim
from mrfob_sim.node_utils import (
    add_named_validator,
    declare_scheduling,
    declare_choice,
    declare_float,
    finite_or_reason,
    MODES,
    ns_from_stamp,
    run_node,
    stamp_from_ns,
    state_qos,
)
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

_SCHEDULE = ('schedule_t', 'schedule_J_e', 'schedule_k_e', 'schedule_zeta', 'schedule_d_e')
_LIVE = ('J_e', 'k_e', 'd_e', 'zeta', 'damping')


class EnvironmentNode(Node):
    """Publish ``environment_state``; subscribe ``actuator_state`` (see module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('environment', **kwargs)
        self.timing = declare_choice(self, 'timing', 'realtime', MODES,
                                     'realtime: wall-clock timer; lockstep: one step per '
                                     'actuator state, on simulation time', read_only=True)
        rate_hz = declare_float(self, 'rate_hz', 2000.0, 'control (exchange) rate [Hz]',
                                1.0, 1e5, read_only=True)
        h = declare_float(self, 'h', DEFAULT_DT, 'RK4 integration step [s]', 1e-7, 1e-1,
                          read_only=True)
        k = declare_float(self, 'k', 58.0, 'series spring stiffness k (as the actuator) '
                          '[N m/rad]', 1e-6, 1e9, read_only=True)
        coupling = declare_choice(self, 'coupling', 'split_extrapolate',
                                  [c for c in COUPLINGS if c != 'monolithic'],
                                  'how the spring torque is formed from the partner value',
                                  read_only=True)
        declare_float(self, 'J_e', 1.0, 'environment inertia J_e [kg m^2], > 0', 0.0, 1e6)
        declare_float(self, 'k_e', 100.0, 'environment stiffness k_e [N m/rad]', 0.0, 1e9)
        declare_float(self, 'd_e', 0.0, 'environment damping d_e [N m s/rad] (used when '
                      'damping = d_e)', 0.0, 1e9)
        declare_float(self, 'zeta', 1.0, 'environment damping ratio zeta [-], d_e = 2 zeta '
                      'sqrt(k_e J_e) (used when damping = zeta; 1 = critically damped)', 0.0,
                      1e3)
        declare_choice(self, 'damping', 'zeta', ('zeta', 'd_e'),
                       'which parameter gives the damping: zeta (ratio) or d_e (direct)')
        units = {'schedule_t': 'switch times [s], increasing, > 0',
                 'schedule_J_e': 'J_e from each switch on [kg m^2]',
                 'schedule_k_e': 'k_e from each switch on [N m/rad]',
                 'schedule_zeta': 'zeta from each switch on [-] (damping = zeta)',
                 'schedule_d_e': 'd_e from each switch on [N m s/rad] (damping = d_e)'}
        for name in _SCHEDULE:
            self.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY, description=units[name],
                read_only=True))

        self.period = 1.0 / rate_hz
        self.period_ns = round(self.period * 1e9)
        self.sim = EnvironmentSim(k, self._schedule(), coupling=coupling, h=h)
        self._theta = 0.0
        self._theta_dot = 0.0
        self._theta_stamp = -1  # realtime: newest actuator state stamp [ns]
        self._k = 0  # lockstep: index of the next actuator state expected
        self._last = self._state_msg(0)

        qos = state_qos(self.timing)
        self._pub = self.create_publisher(EnvironmentState, 'environment_state', qos)
        self.create_subscription(ActuatorState, 'actuator_state', self._on_actuator, qos)
        self._announce = None
        if self.timing == 'lockstep':
            # Announce the initial state until the actuator starts the run.
            self._announce = self.create_timer(0.05, lambda: self._pub.publish(self._last))
        else:
            self.create_timer(self.period, self._tick_realtime)
        declare_scheduling(self)  # before the validator: not a parameter it checks
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)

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
        arrays = {n: self._array(n) for n in _SCHEDULE}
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
        changes = {}
        for p in parameters:
            reason = finite_or_reason(p.name, p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            if p.name in _LIVE:
                changes[p.name] = p.value
        if changes:
            if changes.get('damping', 'zeta') not in ('zeta', 'd_e'):
                return SetParametersResult(
                    successful=False, reason=f"damping {changes['damping']!r} is not one of "
                                             'zeta, d_e')
            try:
                self._live_params(changes)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f'invalid environment: '
                                                                    f'{exc}')
        return SetParametersResult(successful=True)

    def _apply(self, parameters) -> None:
        if any(p.name in _LIVE for p in parameters):
            self.sim.set_environment(self._live_params())
            active = self.sim.active(self.period)
            self.get_logger().info(
                f'environment from t = {self.sim.t:.4f} s: J_e = {active.J_e} kg m^2, '
                f'd_e = {active.damping:.6g} N m s/rad, k_e = {active.k_e} N m/rad')

    # ---------------------------------------------------------------- stepping
    def _state_msg(self, stamp_ns: int) -> EnvironmentState:
        x = self.sim.x
        active = self.sim.active(self.period)
        msg = EnvironmentState()
        msg.header.stamp = stamp_from_ns(stamp_ns)
        msg.q, msg.q_dot = float(x[2]), float(x[3])
        msg.j_e, msg.d_e, msg.k_e = active.J_e, active.damping, active.k_e
        return msg

    def _on_actuator(self, msg: ActuatorState) -> None:
        if self.timing != 'lockstep':
            # A delayed state (older stamp than the newest) must not replace a newer one.
            stamp = ns_from_stamp(msg.header.stamp)
            if stamp < self._theta_stamp:
                return
            self._theta_stamp = stamp
            self._theta, self._theta_dot = msg.theta, msg.theta_dot
            return
        k = round(ns_from_stamp(msg.header.stamp) / self.period_ns)
        if k == self._k - 1:  # a re-sent state: answer with the same message
            self._pub.publish(self._last)
            return
        if k != self._k:
            self.get_logger().warn(f'lockstep: got actuator state for step {k}, expected '
                                   f'{self._k}; ignored')
            return
        if self._announce is not None:
            self.destroy_timer(self._announce)
            self._announce = None
        self.sim.step(msg.theta, msg.theta_dot, self.period)
        self._k += 1
        self._last = self._state_msg(self._k * self.period_ns)
        self._pub.publish(self._last)

    def _tick_realtime(self) -> None:
        if not (math.isfinite(self._theta) and math.isfinite(self._theta_dot)):
            self.get_logger().error('actuator state is not finite; holding the environment',
                                    throttle_duration_sec=1.0)
            return
        self.sim.step(self._theta, self._theta_dot, self.period)
        self._last = self._state_msg(self.get_clock().now().nanoseconds)
        self._pub.publish(self._last)


def main(args=None) -> None:
    """Run the environment node."""
    run_node(EnvironmentNode, args)


if __name__ == '__main__':
    main()
