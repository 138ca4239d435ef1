"""Force controller node: PD plus the selected friction compensation, on timer callbacks.

    tau_m = sat(u + tau_frc_hat),   u = tau_ref + P tau_err + D d_f(tau_err),
    tau_err = tau_ref - tau_e

with tau_frc_hat from the MR-FOB of eq. (2) (``mode = mrfob``), the model-based feed-forward of
eq. (21) (``model``), a conventional DOB (``dob``) or nothing (``none``); the maths is
:class:`mrfob_control.core.compensation.ForceController`, the same code the offline runner uses.

Live tuning: ``mode``, ``J_r``, ``f_r``, ``omega_q``, ``P``, ``D`` (and the others not marked
read-only) can be changed with ``ros2 param set`` while the loop runs; a change takes effect on
the next tick, bumplessly for the observer (no torque jump beyond what the new parameters
imply). A change is validated as a whole parameter set: non-finite or out-of-range values are
rejected with the rule they break, and an MR-FOB setting that breaks the paper's passivity
conditions at the environment and control ports (Lemmas 1, 3, 4, checked by
:func:`mrfob_control.core.passivity.check_mrfob_parameters` for the nominal ``J_m`` and ``k``
declared here) is rejected with the violated condition, unless ``allow_non_passive`` is true
(then accepted with a warning). A rejected change leaves the previous values in force.

Timing (``timing``):

- ``realtime``: wall-clock timer at ``rate_hz`` (``trigger = timer``), or a tick on each new
  actuator state with the timer as watchdog (``trigger = state``: no wait for the timer's
  phase, see docs/realtime.md); no actuator state for ``stale_periods``
  periods gives zero torque and ``stale_input`` in the controller state; an actuator state
  flagged ``environment_lost`` gives zero torque and ``environment_lost`` (observer held);
  a state stamped earlier than the newest one received (delayed) is dropped.
- ``lockstep``: ``use_sim_time`` on; the timer runs on simulation time (``/clock`` from the
  actuator node). The tick at t_k is computed once both the timer for t_k has fired and the
  actuator state stamped t_k (and, with ``wait_for_reference``, tau_ref stamped t_k) are in;
  a re-sent state is answered with the same command. The sample at t = 0, before the first
  timer expiry, is computed when its inputs arrive.
"""

from __future__ import annotations

import math
import time

from mrfob_control.core.compensation import COMPENSATIONS, ControllerParams, ForceController, \
    VELOCITY_SOURCES
from mrfob_control.core.passivity import check_mrfob_parameters, sampled_guard_cases
from mrfob_control.core.pd import PDParams
from mrfob_control.core.velocity import VelocityParams
from mrfob_interfaces.msg import ActuatorState, ControllerState, TorqueCommand, TorqueReference
from mrfob_sim.core.friction import StribeckFriction, TABLE_I
from mrfob_sim.node_utils import (
    add_named_validator,
    declare_scheduling,
    declare_choice,
    declare_float,
    declare_int,
    finite_or_reason,
    MODES,
    ns_from_stamp,
    run_node,
    stamp_from_ns,
    state_qos,
)
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

_VALIDATION = TABLE_I['validation']
# Parameters that make up ControllerParams (all live).
_CORE = ('mode', 'J_r', 'f_r', 'omega_q', 'P', 'D', 'omega_d', 'velocity', 'omega_v',
         'tau_max', 'model.f_m', 'model.f_c', 'model.f_s', 'model.v_s', 'model.v_eps')
_GUARDED = ('mode', 'J_r', 'f_r', 'omega_q', 'allow_non_passive')


class ControllerNode(Node):
    """Subscribe ``actuator_state``, ``tau_ref``; publish ``tau_m_cmd``, ``controller_state``."""

    def __init__(self, **kwargs) -> None:
        overrides = list(kwargs.pop('parameter_overrides', None) or [])
        timing = next((p.value for p in overrides if p.name == 'timing'), None)
        if timing == 'lockstep' and not any(p.name == 'use_sim_time' for p in overrides):
            overrides.append(Parameter('use_sim_time', value=True))
        super().__init__('controller', parameter_overrides=overrides, **kwargs)
        self.timing = declare_choice(self, 'timing', 'realtime', MODES,
                                     'realtime: wall-clock timer; lockstep: timer on '
                                     'simulation time, one tick per actuator step',
                                     read_only=True)
        if self.timing == 'lockstep' and not self.get_parameter('use_sim_time').value:
            msg = 'timing = lockstep needs use_sim_time = true'
            raise ValueError(msg)
        rate_hz = declare_float(self, 'rate_hz', 2000.0, 'controller rate [Hz]', 1.0, 1e5,
                                read_only=True)
        declare_choice(self, 'mode', 'mrfob', COMPENSATIONS, 'friction compensation')
        declare_float(self, 'J_r', 1.1 * _VALIDATION['J_m'], 'MR-FOB reference inertia J_r '
                      '(DOB: nominal inertia J_n) [kg m^2], > 0', 0.0, 1e6)
        declare_float(self, 'f_r', 0.0, 'MR-FOB reference viscous friction f_r [N m s/rad]',
                      0.0, 1e6)
        declare_float(self, 'omega_q', _VALIDATION['omega_q'], 'observer low-pass cut-off '
                      'omega_q [rad/s] (not Hz; 20 Hz = 125.66 rad/s), > 0', 0.0, 1e7)
        declare_float(self, 'P', _VALIDATION['P'], 'PD proportional gain P [-]', 0.0, 1e4)
        declare_float(self, 'D', _VALIDATION['D'], 'PD derivative gain D [s]', 0.0, 1e3)
        declare_float(self, 'omega_d', PDParams().omega_d, 'PD derivative filter cut-off '
                      '[rad/s], > 0', 0.0, 1e7)
        declare_choice(self, 'velocity', 'given', VELOCITY_SOURCES,
                       "theta' source: given (actuator's theta_dot) or estimated from theta")
        declare_float(self, 'omega_v', VelocityParams().omega_v, 'velocity estimator cut-off '
                      '[rad/s], > 0', 0.0, 1e7)
        declare_float(self, 'tau_max', 50.0, 'clamp of the commanded torque |tau_m| [N m]',
                      0.0, 1e6)
        model = StribeckFriction()
        for name, unit in (('f_m', 'N m s/rad'), ('f_c', 'N m'), ('f_s', 'N m'),
                           ('v_s', 'rad/s'), ('v_eps', 'rad/s')):
            declare_float(self, 'model.' + name, getattr(model, name),
                          f'model-based compensation: identified {name} of eq. (21) [{unit}]',
                          0.0, 1e6)
        self.J_m = declare_float(self, 'J_m', _VALIDATION['J_m'], 'nominal actuator inertia '
                                 'J_m the passivity guard checks J_r against [kg m^2]', 1e-9,
                                 1e6, read_only=True)
        self.k_spring = declare_float(self, 'k', _VALIDATION['k'], 'nominal series stiffness '
                                      'k for the passivity guard [N m/rad]', 1e-6, 1e9,
                                      read_only=True)
        self.declare_parameter('allow_non_passive', False, ParameterDescriptor(
            type=ParameterType.PARAMETER_BOOL,
            description='accept MR-FOB settings that break the passivity conditions (warns)'))
        self.stale_periods = declare_int(self, 'stale_periods', 4, 'realtime: zero torque when '
                                         'the newest actuator state is older than this many '
                                         'periods [1]', 1, 100000)
        self.trigger = declare_choice(
            self, 'trigger', 'timer', ('timer', 'state'),
            'realtime: timer = tick on the rate_hz timer with the newest actuator state (the '
            "paper's sampled controller; the state waits up to one period for the timer); "
            'state = tick on each new actuator state (no wait; the timer then only flags '
            'stale input); lockstep ignores it', read_only=True)
        self.wait_for_reference = self.declare_parameter(
            'wait_for_reference', True, ParameterDescriptor(
                type=ParameterType.PARAMETER_BOOL, read_only=True,
                description='lockstep: wait for tau_ref stamped t_k before ticking')).value

        self.period = 1.0 / rate_hz
        self.period_ns = round(self.period * 1e9)
        self.core = ForceController(self._core_params({}))
        self._check_passivity(self._core_params({}), self.get_parameter('allow_non_passive')
                              .value, at_start=True)

        qos = state_qos(self.timing)
        self._cmd_pub = self.create_publisher(TorqueCommand, 'tau_m_cmd', qos)
        self._state_pub = self.create_publisher(ControllerState, 'controller_state', qos)
        self.create_subscription(ActuatorState, 'actuator_state', self._on_state, qos)
        self.create_subscription(TorqueReference, 'tau_ref', self._on_reference, qos)
        declare_scheduling(self)  # before the validator: not a parameter it checks
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.tick = 0
        self._tau_ref = 0.0
        self._state = None
        if self.timing == 'lockstep':
            self._states = {}  # k -> ActuatorState
            self._refs = {}  # k -> tau_ref
            self._due = {0}  # ticks whose timer fired (t = 0: before the first expiry)
            self._done_k = -1
            self._last_cmd = None
            self._last_out = None
        else:
            self._state_time = -math.inf
            self._state_stamp = -1  # newest actuator state stamp [ns] (delayed ones dropped)
        self.create_timer(self.period, self._on_timer)

    @property
    def last_step(self) -> int:
        """Lockstep: index k of the last computed tick (-1 before the first)."""
        return self._done_k if self.timing == 'lockstep' else self.tick - 1

    # ---------------------------------------------------------------- parameters
    def _core_params(self, changes: dict) -> ControllerParams:
        v = {n: self.get_parameter(n).value for n in _CORE}
        v.update({n: val for n, val in changes.items() if n in _CORE})
        return ControllerParams(
            compensation=v['mode'], pd=PDParams(P=v['P'], D=v['D'], omega_d=v['omega_d']),
            J_r=v['J_r'], f_r=v['f_r'], omega_q=v['omega_q'],
            model=StribeckFriction(f_c=v['model.f_c'], f_s=v['model.f_s'], v_s=v['model.v_s'],
                                   f_m=v['model.f_m'], v_eps=v['model.v_eps']),
            velocity=v['velocity'], velocity_params=VelocityParams(omega_v=v['omega_v']),
            tau_max=v['tau_max'])

    def _check_passivity(self, params: ControllerParams, allow: bool,
                         at_start: bool = False) -> str | None:
        """Return a rejection reason, or None (warn when allowed or only sampled-data fails)."""
        if params.compensation != 'mrfob':
            return None
        report = check_mrfob_parameters(self.J_m, self.k_spring, params.J_r, params.f_r,
                                        params.omega_q)
        if not report.passive:
            reason = f'passivity: {report.reason}'
            if not allow:
                if at_start:
                    raise ValueError(reason + ' (set allow_non_passive to run anyway)')
                return reason + ' (set allow_non_passive to override)'
            self.get_logger().warn(f'allow_non_passive: accepting a non-passive MR-FOB '
                                   f'setting; {reason}')
            return None
        # Sampled-data check at this controller's period: a warning only, since the paper's
        # guarantee is continuous-time.
        sampled = check_mrfob_parameters(
            self.J_m, self.k_spring, params.J_r, params.f_r, params.omega_q,
            sample_period=self.period, cases=sampled_guard_cases())
        if not sampled.passive:
            self.get_logger().warn(f'passive in continuous time, but not at {1 / self.period:g}'
                                   f' Hz sampled-data: {sampled.reason}')
        return None

    def _validate(self, parameters) -> SetParametersResult:
        changes = {}
        for p in parameters:
            reason = finite_or_reason(p.name, p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            changes[p.name] = p.value
        if not any(n in changes for n in (*_CORE, 'allow_non_passive')):
            return SetParametersResult(successful=True)
        try:
            candidate = self._core_params(changes)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if any(n in changes for n in _GUARDED):
            allow = changes.get('allow_non_passive',
                                self.get_parameter('allow_non_passive').value)
            reason = self._check_passivity(candidate, allow)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply(self, parameters) -> None:
        if any(p.name in _CORE for p in parameters):
            # Between two ticks (one executor thread): the next tick uses the new values.
            self.core.set_params(self._core_params({}))
        for p in parameters:
            if p.name == 'stale_periods':
                self.stale_periods = p.value

    # ---------------------------------------------------------------- inputs
    def _on_reference(self, msg: TorqueReference) -> None:
        if self.timing == 'lockstep':
            k = round(ns_from_stamp(msg.header.stamp) / self.period_ns)
            if k > self._done_k:
                self._refs[k] = msg.tau_ref
                self._try_tick(k)
            return
        self._tau_ref = msg.tau_ref

    def _on_state(self, msg: ActuatorState) -> None:
        if self.timing == 'lockstep':
            k = round(ns_from_stamp(msg.header.stamp) / self.period_ns)
            if k == self._done_k and self._last_cmd is not None:
                self._cmd_pub.publish(self._last_cmd)  # the actuator re-sent: answer again
                if msg.environment_lost and not self._last_out.environment_lost:
                    # Issue 7: the actuator waits for a lost environment; say so once in
                    # controller_state (same stamp and values, the flag set).
                    self._last_out.environment_lost = True
                    self._state_pub.publish(self._last_out)
                    self.get_logger().warn('lockstep: the actuator reports environment_lost')
            elif k > self._done_k:
                self._states[k] = msg
                self._try_tick(k)
            return
        # A delayed state (older stamp than the newest) must not replace a newer one: the
        # jump back in tau_e would kick the D term (issue 7: no torque spike from a burst).
        stamp = ns_from_stamp(msg.header.stamp)
        if stamp < self._state_stamp:
            return
        self._state_stamp = stamp
        self._state = msg
        self._state_time = time.monotonic()
        if self.trigger == 'state':
            self._compute(self._tau_ref, msg, self.get_clock().now().nanoseconds, stale=False)

    def _on_timer(self) -> None:
        if self.timing == 'lockstep':
            k = round(self.get_clock().now().nanoseconds / self.period_ns)
            if k > self._done_k:
                self._due.add(k)
                self._try_tick(k)
            return
        stale = (self._state is None
                 or time.monotonic() - self._state_time > self.stale_periods * self.period)
        if self.trigger == 'state' and not stale:
            return  # the states drive the ticks; the timer only watches for their absence
        self._compute(self._tau_ref, self._state, self.get_clock().now().nanoseconds, stale)

    # ---------------------------------------------------------------- ticking
    def _try_tick(self, k: int) -> None:
        if k not in self._due or k not in self._states:
            return
        if self.wait_for_reference and k not in self._refs:
            return
        tau_ref = self._refs.pop(k, self._tau_ref)
        self._tau_ref = tau_ref
        state = self._states.pop(k)
        self._due.discard(k)
        self._done_k = k
        self._last_cmd, self._last_out = self._compute(tau_ref, state, k * self.period_ns,
                                                       stale=False)

    def _compute(self, tau_ref: float, state: ActuatorState | None, stamp_ns: int,
                 stale: bool) -> tuple[TorqueCommand, ControllerState]:
        out = ControllerState()
        out.header.stamp = stamp_from_ns(stamp_ns)
        params = self.core.params
        lost = state is not None and state.environment_lost
        out.environment_lost = lost
        if stale or not (math.isfinite(state.tau_e) and math.isfinite(state.theta)):
            tau_m = 0.0  # fail safe: never command from stale or broken data
            out.stale_input = True
            out.tau_e = float('nan') if state is None else state.tau_e
        elif lost and self.timing == 'realtime':
            # The actuator applies 0 N m while the environment is lost: command the same and
            # hold the observer and PD states (as for stale input) so that it resumes cleanly.
            tau_m = 0.0
            out.tau_e = state.tau_e
        else:
            theta_dot = state.theta_dot if params.velocity == 'given' else None
            tau_m = self.core.update(tau_ref, state.tau_e, state.theta, theta_dot, self.period)
            out.tau_e = state.tau_e
            out.u, out.tau_frc_hat, out.theta_dot = (self.core.u, self.core.tau_frc_hat,
                                                     self.core.theta_dot)
            out.saturated = abs(self.core.u + self.core.tau_frc_hat) > params.tau_max
        out.tau_ref = tau_ref
        out.tau_err = tau_ref - out.tau_e
        out.tau_m = tau_m
        out.mode = params.compensation
        out.j_r, out.f_r, out.omega_q = params.J_r, params.f_r, params.omega_q
        out.tick = self.tick
        self.tick += 1
        cmd = TorqueCommand()
        cmd.header.stamp = out.header.stamp
        cmd.tau_m = tau_m
        if not out.stale_input:
            cmd.state_stamp = state.header.stamp  # lets the actuator time the loop
        self._cmd_pub.publish(cmd)
        self._state_pub.publish(out)
        return cmd, out


def main(args=None) -> None:
    """Run the controller node."""
    run_node(ControllerNode, args)


if __name__ == '__main__':
    main()

