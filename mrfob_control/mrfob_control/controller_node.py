"""Force controller node: PD plus the selected friction compensation, on timer callbacks.

    tau_m = sat(u + tau_frc_hat),   u = tau_ref + P tau_err + D d_f(tau_err),
    tau_err = tau_ref - tau_e

with tau_frc_hat from the MR-FOB of eq. (2) (``mode = mrfob``), the model-based feed-forward of
eq. (21) (``model``), a conventional DOB (``dob``) or nothing (``none``); the maths is
:class:`mrfob_control.core.compensation.ForceController`, the same code the offline runner uses.
Parameters: :data:`mrfob_control.schemas.CONTROLLER` (``docs/parameters.md``).

Live tuning: ``mode``, ``J_r``, ``f_r``, ``omega_q``, ``P``, ``D`` (and the others not marked
read-only) can be changed with ``ros2 param set`` while the loop runs; a change takes effect on
the next tick, bumplessly for the observer (no torque jump beyond what the new parameters
imply). A change is validated as a whole parameter set: non-finite or out-of-range values are
rejected with the rule they break, and an MR-FOB setting that breaks the paper's passivity
conditions at the environment and control ports (Lemmas 1, 3, 4, checked by
:func:`mrfob_control.core.passivity.check_mrfob_parameters` for the nominal ``J_m`` and ``k``
declared here) is rejected with the violated condition, unless ``allow_non_passive`` is true
(then accepted with a warning). A rejected change leaves the previous values in force.

Timing (``timing``, :mod:`mrfob_control.ros.timing`):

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

from mrfob_control.core.compensation import ControllerParams, ForceController
from mrfob_control.core.passivity import check_mrfob_parameters, sampled_guard_cases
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
    StepMailbox,
)
from mrfob_control.schema import build
from mrfob_control.schemas import CONTROLLER
from mrfob_interfaces.msg import ActuatorState, ControllerState, TorqueCommand, TorqueReference
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

# Parameters that make up ControllerParams (all live), and those the passivity guard judges.
_CORE = tuple(p.name for p in CONTROLLER.feeding())
_GUARDED = ('mode', 'J_r', 'f_r', 'omega_q', 'allow_non_passive')
_MIN_DT = 1e-6  # [s] two ticks closer than this (a burst of states) count as this far apart


class ControllerNode(Node):
    """Subscribe ``actuator_state``, ``tau_ref``; publish ``tau_m_cmd``, ``controller_state``."""

    def __init__(self, **kwargs) -> None:
        overrides = list(kwargs.pop('parameter_overrides', None) or [])
        timing = next((p.value for p in overrides if p.name == 'timing'), None)
        if timing == 'lockstep' and not any(p.name == 'use_sim_time' for p in overrides):
            overrides.append(Parameter('use_sim_time', value=True))
        super().__init__('controller', parameter_overrides=overrides, **kwargs)
        p = declare(self, CONTROLLER)
        self.timing = p['timing']
        if self.timing == 'lockstep' and not self.get_parameter('use_sim_time').value:
            msg = 'timing = lockstep needs use_sim_time = true'
            raise ValueError(msg)
        self.clock = StepClock.from_rate(p['rate_hz'])
        self.period = self.clock.period
        self.J_m, self.k_spring = p['J_m'], p['k']
        self.stale_periods = p['stale_periods']
        self.trigger = p['trigger']
        self.wait_for_reference = p['wait_for_reference']
        self.core = ForceController(self._core_params({}))
        self._check_passivity(self.core.params, p['allow_non_passive'], at_start=True)

        qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        lockstep = self.timing == 'lockstep'
        self._cmd_pub = self.create_publisher(TorqueCommand, 'tau_m_cmd', out_qos)
        self._state_pub = self.create_publisher(ControllerState, 'controller_state', out_qos)
        self.create_subscription(
            ActuatorState, 'actuator_state',
            self._on_state_lockstep if lockstep else self._on_state_realtime, qos)
        self.create_subscription(
            TorqueReference, 'tau_ref',
            self._on_reference_lockstep if lockstep else self._on_reference_realtime, qos)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.tick = 0
        self._tau_ref = 0.0
        self._out, self._cmd = ControllerState(), TorqueCommand()  # realtime: reused
        if lockstep:
            self._states = StepMailbox()  # k -> ActuatorState
            self._refs = StepMailbox()  # k -> tau_ref
            self._due = {0}  # ticks whose timer fired (t = 0: before the first expiry)
            self._done = LastReply()  # the last tick: (TorqueCommand, ControllerState)
        else:
            self._state = NewestSample()  # newest ActuatorState
            self._last_update_ns = None  # when the core last ran [ns, node clock]
            self._last_state_ns = -1  # stamp of the state it ran with [ns]
        self.create_timer(self.period, self._on_timer_lockstep if lockstep
                          else self._on_timer_realtime)
        c = self.core.params
        gains = (f'J_r {c.J_r:g} kg m^2, f_r {c.f_r:g} N m s/rad, omega_q {c.omega_q:g} rad/s, '
                 if c.compensation in ('mrfob', 'dob') else '')
        self.get_logger().info(
            f'ready: {self.timing} at {p["rate_hz"]:g} Hz, mode {c.compensation} ({gains}'
            f'P {c.pd.P:g}, D {c.pd.D:g} s), tau_max {c.tau_max:g} N m, trigger '
            f'{self.trigger}, passivity guard J_m {self.J_m:g} kg m^2, k {self.k_spring:g} '
            'N m/rad')

    @property
    def last_step(self) -> int:
        """Lockstep: index k of the last computed tick (-1 before the first)."""
        return self._done.step if self.timing == 'lockstep' else self.tick - 1

    # ---------------------------------------------------------------- parameters
    def _core_params(self, changes: dict) -> ControllerParams:
        values = {n: self.get_parameter(n).value for n in _CORE}
        values.update({n: val for n, val in changes.items() if n in _CORE})
        return build(ControllerParams, CONTROLLER, values)

    def _check_passivity(self, params: ControllerParams, allow: bool,
                         at_start: bool = False) -> str | None:
        """Return a rejection reason, or None (warn when allowed or only sampled-data fails)."""
        if params.compensation != 'mrfob':
            return None
        report = check_mrfob_parameters(self.J_m, self.k_spring, params.J_r, params.f_r,
                                        params.omega_q)
        if not report.passive:
            why = f'passivity: {report.reason}'
            if not allow:
                if at_start:
                    raise ValueError(why + ' (set allow_non_passive to run anyway)')
                return why + ' (set allow_non_passive to override)'
            self.get_logger().warn(f'allow_non_passive: accepting a non-passive MR-FOB '
                                   f'setting; {why}')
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
        why = reason(CONTROLLER, parameters)
        if why:
            return rejected(why)
        changes = {p.name: p.value for p in parameters}
        if not any(n in changes for n in (*_CORE, 'allow_non_passive')):
            return rejected(None)
        try:
            candidate = self._core_params(changes)
        except ValueError as exc:
            return rejected(str(exc))
        if any(n in changes for n in _GUARDED):
            allow = changes.get('allow_non_passive',
                                self.get_parameter('allow_non_passive').value)
            return rejected(self._check_passivity(candidate, allow))
        return rejected(None)

    def _apply(self, parameters) -> None:
        if any(p.name in _CORE for p in parameters):
            # Between two ticks (one executor thread): the next tick uses the new values.
            self.core.set_params(self._core_params({}))
        for p in parameters:
            if p.name == 'stale_periods':
                self.stale_periods = p.value

    # ---------------------------------------------------------------- realtime
    def _on_reference_realtime(self, msg: TorqueReference) -> None:
        self._tau_ref = msg.tau_ref

    def _on_state_realtime(self, msg: ActuatorState) -> None:
        # A delayed state (older stamp than the newest) must not replace a newer one: the
        # jump back in tau_e would kick the D term (no torque spike from a burst).
        if not self._state.offer(msg.header.stamp, msg, time.monotonic()):
            return
        if self.trigger == 'state':
            self._compute(self._tau_ref, msg, self.get_clock().now().nanoseconds, stale=False)

    def _on_timer_realtime(self) -> None:
        stale = (not self._state.received
                 or self._state.age(time.monotonic()) > self.stale_periods * self.period)
        if self.trigger == 'state' and not stale:
            return  # the states drive the ticks; the timer only watches for their absence
        self._compute(self._tau_ref, self._state.value, self.get_clock().now().nanoseconds,
                      stale)

    # ---------------------------------------------------------------- lockstep
    def _on_reference_lockstep(self, msg: TorqueReference) -> None:
        k = self.clock.step(msg.header.stamp)
        if self._refs.put(k, msg.tau_ref, first=self._done.step + 1):
            self._try_tick(k)

    def _on_state_lockstep(self, msg: ActuatorState) -> None:
        k = self.clock.step(msg.header.stamp)
        if self._done.is_repeat(k):
            cmd, out = self._done.reply
            self._cmd_pub.publish(cmd)  # the actuator re-sent: answer again
            if msg.environment_lost and not out.environment_lost:
                # The actuator waits for a lost environment; say so once in controller_state
                # (same stamp and values, the flag set).
                out.environment_lost = True
                self._state_pub.publish(out)
                self.get_logger().warn('lockstep: the actuator reports environment_lost')
        elif self._states.put(k, msg, first=self._done.step + 1):
            self._try_tick(k)

    def _on_timer_lockstep(self) -> None:
        k = self.clock.index(self.get_clock().now().nanoseconds)
        if k > self._done.step:
            self._due.add(k)
            self._try_tick(k)

    def _try_tick(self, k: int) -> None:
        if k not in self._due or k not in self._states:
            return
        if self.wait_for_reference and k not in self._refs:
            return
        tau_ref = self._refs.pop(k, self._tau_ref)
        self._tau_ref = tau_ref
        state = self._states.pop(k)
        self._due.discard(k)
        self._done.set(k, self._compute(tau_ref, state, self.clock.ns(k), stale=False))

    # ---------------------------------------------------------------- ticking
    def _elapsed(self, state: ActuatorState, now_ns: int) -> tuple[float, float | None]:
        """Return (time since the core last ran [s], torque applied meanwhile or None).

        Lockstep: the period, and the core's own command (the exact offline loop). Realtime:
        the time that really elapsed (a missed timer period is not one period), and the
        actuator's applied torque when a new state says it did not apply the command
        (clamped, timed out, environment lost), so that it is not read as friction.
        """
        if self.timing == 'lockstep':
            return self.period, None
        last, self._last_update_ns = self._last_update_ns, now_ns
        dt = self.period if last is None else max((now_ns - last) * 1e-9, _MIN_DT)
        stamp = ns_from_stamp(state.header.stamp)
        fresh, self._last_state_ns = stamp > self._last_state_ns, max(stamp, self._last_state_ns)
        deviated = state.command_timeout or state.environment_lost or state.saturated
        return dt, (state.tau_m if fresh and deviated else None)

    def _compute(self, tau_ref: float, state: ActuatorState | None, stamp_ns: int,
                 stale: bool) -> tuple[TorqueCommand, ControllerState]:
        # Realtime fills two reused messages (publish() serializes at once; building one costs
        # more than filling it); lockstep keeps each tick's pair to answer a re-sent state.
        realtime = self.timing == 'realtime'
        out = self._out if realtime else ControllerState()
        cmd = self._cmd if realtime else TorqueCommand()
        set_stamp(out.header.stamp, stamp_ns)
        params = self.core.params
        lost = state is not None and state.environment_lost
        out.environment_lost = lost
        out.stale_input = out.saturated = False
        out.u = out.tau_frc_hat = out.theta_dot = 0.0
        if stale or not (math.isfinite(state.tau_e) and math.isfinite(state.theta)):
            tau_m = 0.0  # fail safe: never command from stale or broken data
            self.core.hold()
            out.stale_input = True
            out.tau_e = float('nan') if state is None else state.tau_e
        elif lost and realtime:
            # The actuator applies 0 N m while the environment is lost: command the same and
            # hold the observer and PD states (as for stale input) so that it resumes cleanly.
            tau_m = 0.0
            self.core.hold()
            out.tau_e = state.tau_e
        else:
            theta_dot = state.theta_dot if params.velocity == 'given' else None
            dt, applied = self._elapsed(state, stamp_ns)
            tau_m = self.core.update(tau_ref, state.tau_e, state.theta, theta_dot, dt,
                                     tau_applied=applied)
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
        set_stamp(cmd.header.stamp, stamp_ns)
        cmd.tau_m = tau_m
        if out.stale_input:
            cmd.state_stamp.sec = cmd.state_stamp.nanosec = 0
        else:  # lets the actuator time the loop
            cmd.state_stamp.sec = state.header.stamp.sec
            cmd.state_stamp.nanosec = state.header.stamp.nanosec
        self._cmd_pub.publish(cmd)
        self._state_pub.publish(out)
        return cmd, out


def main(args=None) -> None:
    """Run the controller node."""
    run_node(ControllerNode, args)


if __name__ == '__main__':
    main()
