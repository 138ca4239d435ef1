"""Force controller node: PD plus the selected friction compensation, per joint, on a timer.

    tau_m = sat(u + tau_frc_hat),   u = tau_ref + P tau_err + D d_f(tau_err),
    tau_err = tau_ref - tau_e

with tau_frc_hat from the MR-FOB of eq. (2) (``mode = mrfob``), the model-based feed-forward of
eq. (21) (``model``), a conventional DOB (``dob``) or nothing (``none``), for each joint of
``joints`` (:class:`mrfob_control.core.joints.JointControllers`: the kernel the offline runner
uses, one call per tick for all joints). Parameters: :func:`mrfob_control.schemas.
controller_schema` (``docs/parameters.md``); per-joint ones are ``<joint>.<name>`` with more
than one joint, plain names with one. Interface profiles (``interface``): the mrfob messages
(one joint) or the ros2_control conventions (``joint_state``), :mod:`mrfob_control.interfaces`.

Managed node (``rclpy.lifecycle``): configure builds the controllers from the parameters and
checks them; activate starts from zero (observers and filters empty) and starts the output;
deactivate sends 0 N m for every joint once, then nothing; cleanup forgets the controllers.
``autostart`` (default true) configures and activates at start, as a plain node.

Live tuning: the per-joint parameters not marked read-only can be changed with
``ros2 param set`` while the loop runs; a change takes effect on the next tick, bumplessly for
the observer. A change is validated as a whole parameter set, joint by joint: out-of-range
values are rejected with the rule they break, and an MR-FOB setting that breaks the paper's
passivity conditions at the environment and control ports (Lemmas 1, 3, 4, checked by
:func:`mrfob_control.core.passivity.guard` for that joint's nominal ``J_m`` and ``k`` and
its PD) is rejected with the violated condition, unless ``allow_non_passive`` is true (then
accepted with a warning). A setting whose sampled loop is unstable at this node's rate
(:func:`mrfob_control.core.passivity.loop_stability`) is rejected always, naming the pole and
the bound, at start-up too; one that is unstable only with a tick of delay or ticks
gain_scale_interval apart is accepted with a warning. A change refused for one joint changes
nothing.

Timing (``timing``): the real-time and the lockstep drivers of
:mod:`mrfob_control.control_timing` (a tick on wall time, or once a step's inputs are in). In
real time a joint whose input is missing or broken gets 0 N m that tick (named in one
throttled warning), the others run on; an actuator state flagged ``environment_lost`` gives
zero torque (observer held). Lockstep needs ``use_sim_time`` (added by default): the
controller's parameter events then carry simulation time, as its states do.
"""

from __future__ import annotations

import math
import time

from mrfob_control.control_timing import LockstepControl, RealtimeControl
from mrfob_control.controller_guard import controller_verdict
from mrfob_control.controller_io import ControllerOutputs
from mrfob_control.core.compensation import ControllerParams, I_TAU_REF, I_THETA_DOT, I_VALID
from mrfob_control.core.joints import JointControllers
from mrfob_control.core.passivity import GuardVerdict
from mrfob_control.interfaces import make_io
from mrfob_control.ros.diagnostics import Diagnostics, ERROR, OK, RateMeter, Status, WARN
from mrfob_control.ros.parameters import add_named_validator, declare, descriptor, reason, \
    rejected
from mrfob_control.ros.runner import destroyed_on_failure, run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import publisher_qos, state_qos, StepClock
from mrfob_control.ros.wire import create_fast_subscription
from mrfob_control.schema import build, check_joint_names, joint_parameter, Schema
from mrfob_control.schemas import CONTROLLER_JOINT, controller_schema
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.parameter import Parameter

_JOINT = Schema('joint', CONTROLLER_JOINT)
# Per-joint parameters that make up ControllerParams (all live), and what the guard judges
# (the sampled loop's stability depends on the PD and the velocity source too).
_CORE = tuple(p.name for p in _JOINT.feeding())
_GUARDED = ('mode', 'J_r', 'f_r', 'omega_q', 'P', 'D', 'omega_d', 'velocity', 'omega_v',
            'allow_non_passive')
_WARN_EVERY = 1.0  # [s] per joint, at most one warning about its input


class ControllerNode(LifecycleNode):
    """Joint states and references in, torque commands and controller states out."""

    @destroyed_on_failure
    def __init__(self, defaults=None, **kwargs) -> None:
        # defaults: name -> value replacing the schema's default (a container's choice)
        overrides = list(kwargs.pop('parameter_overrides', None) or [])
        timing = next((p.value for p in overrides if p.name == 'timing'), None)
        if timing == 'lockstep' and not any(p.name == 'use_sim_time' for p in overrides):
            overrides.append(Parameter('use_sim_time', value=True))
        super().__init__('controller', parameter_overrides=overrides, **kwargs)
        base = controller_schema(['joint1'])
        joints = self.declare_parameter('joints', base['joints'].default,
                                        descriptor(base['joints'])).value
        self.joints = check_joint_names(joints, reserved=base.names)
        self.schema = controller_schema(self.joints).with_defaults(defaults or {})
        p = declare(self, self.schema)
        self.timing = p['timing']
        if self.timing == 'lockstep' and not self.get_parameter('use_sim_time').value:
            # Simulation time (from -p / a params file: the overrides above did not see it):
            # the controller's parameter events then carry t_k, as its states do.
            self.set_parameters([Parameter('use_sim_time', value=True)])
        self.clock = StepClock.from_rate(p['rate_hz'])
        self.period = self.clock.period
        self.interface = p['interface']
        self.stale_periods = p['stale_periods']
        self.gain_scale_interval = p['gain_scale_interval']
        self.trigger = p['trigger']
        self.wait_for_reference = p['wait_for_reference']
        self.core: JointControllers | None = None
        self._active = False
        self.io = self.outputs = self.driver = None
        self._subscriptions = []  # of the configured node
        self._verdicts: dict[str, tuple] = {}
        self._rate = RateMeter()
        self._warned = dict.fromkeys(self.joints, -math.inf)
        self.counts = {'stale': 0, 'faults': 0, 'saturated': 0, 'scaled': 0}
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        Diagnostics(self, self._diagnostics)
        self.tick = 0
        self._autostarting = p['autostart']
        if p['autostart']:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise ValueError(self._configure_error)  # run_node prints it as one line
            self.trigger_activate()
        self._autostarting = False
        # Last: the passivity check of configure runs numpy/scipy, whose BLAS threads must
        # not start under SCHED_FIFO (see mrfob_control.ros.entry).
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])

    @property
    def last_step(self) -> int:
        """Lockstep: index k of the last computed tick (-1 before the first)."""
        if self.timing == 'lockstep' and self.driver is not None:
            return self.driver.last_step
        return self.tick - 1

    @property
    def active(self) -> bool:
        """Whether the node is active (commands go out)."""
        return self._active

    # ---------------------------------------------------------------- parameters
    def _name(self, joint: str, name: str) -> str:
        return joint_parameter(self.joints, joint, name)

    def _joint_values(self, joint: str, changes: dict) -> dict:
        """Return the per-joint values of ``joint`` by plain name, ``changes`` applied."""
        out = {}
        for spec in CONTROLLER_JOINT:
            full = self._name(joint, spec.name)
            out[spec.name] = changes[full] if full in changes else \
                self.get_parameter(full).value
        return out

    def _params(self, joint: str, changes: dict) -> ControllerParams:
        return build(ControllerParams, _JOINT, self._joint_values(joint, changes))

    def _check_passivity(self, joint: str, params: ControllerParams, allow: bool,
                         at_start: bool = False, prefix: str | None = None) -> str | None:
        """Return a rejection reason, or None (warn when allowed or only sampled-data fails).

        An unstable sampled loop is refused even with allow_non_passive (it diverges). With
        several joints the reason starts with ``prefix`` (the parameters being set) or the
        joint's name.
        """
        verdict = self._verdicts[joint] = self._verdict(joint, params)
        if verdict is None:
            return None
        if prefix is None:
            prefix = f'{joint}: ' if len(self.joints) > 1 else ''
        if not verdict.stable:
            return prefix + verdict.stability.reason
        if not verdict.passive:
            text = f'{prefix}passivity: {verdict.reason}'
            if not allow:
                return text + (' (set allow_non_passive to run anyway)' if at_start else
                               ' (set allow_non_passive to override)')
            self.get_logger().warn(f'allow_non_passive: accepting a non-passive MR-FOB '
                                   f'setting; {text}')
        elif verdict.warning:
            # A warning only: the paper's guarantee is continuous-time.
            self.get_logger().warn(prefix + verdict.warning)
        return None

    def _verdict(self, joint: str, params: ControllerParams) -> GuardVerdict | None:
        """Return the guard's verdict of a joint's setting as it will run (controller_guard)."""
        return controller_verdict(self.get_parameter(self._name(joint, 'J_m')).value,
                                  self.get_parameter(self._name(joint, 'k')).value, params,
                                  period=self.period, timing=self.timing,
                                  interface=self.interface,
                                  gain_scale_interval=self.gain_scale_interval)

    def _validate(self, parameters) -> SetParametersResult:
        why = reason(self.schema, parameters)
        if why:
            return rejected(why)
        changes = {p.name: p.value for p in parameters}
        for joint in self.joints:
            touched = {n for n in changes if n in {self._name(joint, c) for c in
                                                   (*_CORE, 'allow_non_passive')}}
            if not touched:
                continue
            names = ', '.join(sorted(touched)) + ': ' if len(self.joints) > 1 else ''
            try:
                candidate = self._params(joint, changes)
            except ValueError as exc:
                return rejected(f'{names}{exc}')
            if any(n in touched for n in (self._name(joint, g) for g in _GUARDED)):
                allow = self._joint_values(joint, changes)['allow_non_passive']
                why = self._check_passivity(joint, candidate, allow, prefix=names)
                if why:
                    return rejected(why)
        return rejected(None)

    def _apply(self, parameters) -> None:
        names = {p.name for p in parameters}
        for i, joint in enumerate(self.joints):
            if self.core is not None and names & {self._name(joint, c) for c in _CORE}:
                # Between two ticks (one executor thread): the next tick uses the new values.
                self.core.set_params(i, self._params(joint, {}))
        for p in parameters:
            if p.name == 'stale_periods':
                self.stale_periods = p.value
            elif p.name == 'gain_scale_interval':
                self.gain_scale_interval = p.value

    # ---------------------------------------------------------------- lifecycle
    def on_configure(self, state) -> TransitionCallbackReturn:
        """Build the joint controllers, check them, create the topics and the timer."""
        try:
            params = [self._params(j, {}) for j in self.joints]
            for joint, prm in zip(self.joints, params, strict=True):
                why = self._check_passivity(
                    joint, prm, self.get_parameter(self._name(joint, 'allow_non_passive'))
                    .value, at_start=True)
                if why:
                    raise ValueError(why)
            settings = {j: {n: self.get_parameter(self._name(j, n)).value
                            for n in ('theta_source', 'tau_e_source')} for j in self.joints}
            settings['commands_topic'] = self.get_parameter('commands_topic').value
            settings['clock'] = self.clock
            settings['lockstep'] = self.timing == 'lockstep'
            out_qos = publisher_qos(self.timing)
            self.io = make_io(self.interface, self, self.joints, out_qos, settings)
        except ValueError as exc:
            self._configure_error = str(exc)
            if not self._autostarting:  # a lifecycle request: its answer carries no reason
                self.get_logger().error(f'configure failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        self.core = JointControllers(params)
        self.outputs = ControllerOutputs(self, self.joints, publisher_qos(self.timing),
                                         self.interface)
        lockstep = self.timing == 'lockstep'
        self.driver = LockstepControl(self) if lockstep else RealtimeControl(self)
        # Realtime, trigger timer: every state reaches the callback, not only the newest (depth
        # 1 dropped the earlier of two that arrived between ticks), where the interface adds up
        # the torque of each (MrfobIO.received); the tick still uses the newest. With trigger
        # state every state received is a tick: a deeper queue would tick on superseded ones.
        depth = self.io.state_depth if self.trigger == 'timer' else 1
        subscribe = (lambda *a, **k: self.create_subscription(*a, **k, raw=True)) \
            if self.io.raw else (lambda *a, **k: create_fast_subscription(self, *a, **k))
        self._subscriptions = [
            subscribe(self.io.state_type, self.io.state_topic, self.driver.on_state,
                      state_qos(self.timing, depth)),
            subscribe(self.io.reference_type, self.io.reference_topic,
                      self.driver.on_reference, state_qos(self.timing))]
        self._log_ready(params)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Start from zero (observers and filters empty) and start the output."""
        self.core.reset()
        self.driver.reset()
        self._active = True
        self.get_logger().info('active: commands go out')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Send 0 N m for every joint once, then nothing."""
        self._active = False
        self.io.publish([0.0] * len(self.joints), time.time_ns(), None, None)
        self.get_logger().info('inactive: sent 0 N m for every joint, no more commands')
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Forget the controllers and their topics."""
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """Stop: 0 N m once if active, then release everything."""
        if self._active:
            self.on_deactivate(state)
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self) -> None:
        """Stop (Ctrl-C, SIGTERM): in real time, 0 N m once if active, as on deactivate.

        A ForwardCommandController keeps the last effort it got; an orderly exit must not
        leave it applied. Lockstep runs end without it (the actuator owns the run's end).
        """
        if self._active and self.timing == 'realtime' and self.io is not None:
            try:
                self.on_deactivate(None)
            except Exception as exc:  # noqa: BLE001 (the context may be going down already)
                self.get_logger().warn(f'could not send 0 N m at exit: {exc}')
        if self.driver is not None:
            self.driver.stop()
        super().destroy_node()
        # rclpy's LifecycleNode leaves its state machine, which holds the rcl node, to the
        # garbage collector: until then the node and its transition_event publisher stay in
        # the graph.
        self._state_machine.destroy_when_not_in_use()

    def _teardown(self) -> None:
        for sub in self._subscriptions:
            self.destroy_subscription(sub)
        self._subscriptions = []
        if self.driver is not None:
            self.driver.stop()
        if self.io is not None:
            self.io.destroy(self)
            self.outputs.destroy(self)
        self.io = self.outputs = self.driver = self.core = None

    def _log_ready(self, params: list[ControllerParams]) -> None:
        parts = []
        for joint, c in zip(self.joints, params, strict=True):
            gains = (f'J_r {c.J_r:g} kg m^2, f_r {c.f_r:g} N m s/rad, omega_q {c.omega_q:g} '
                     'rad/s, ' if c.compensation in ('mrfob', 'dob') else '')
            parts.append(f'{joint + ": " if len(self.joints) > 1 else ""}mode '
                         f'{c.compensation} ({gains}P {c.pd.P:g}, D {c.pd.D:g} s), tau_max '
                         f'{c.tau_max:g} N m')
        self.get_logger().info(
            f'ready: {self.timing} at {1 / self.period:g} Hz, interface {self.interface}, '
            f'{"; ".join(parts)}, trigger {self.trigger}')

    # ---------------------------------------------------------------- ticking
    def compute(self, tau_ref, state, stamp_ns: int, stale: bool, step: int | None = None):
        """One tick for every joint: fill the core's inputs, run it, publish; return the command.

        ``state`` is what the interface read (None: none yet), ``stamp_ns`` the tick's time
        (wall time in real time, t_k in lockstep). The bytes published are kept
        (:attr:`outputs`): lockstep answers a re-sent state with the last tick's command.
        """
        core, io, driver = self.core, self.io, self.driver
        x = core.inputs
        n = len(self.joints)
        lost = state is not None and io.environment_lost(state)
        if stale or state is None:
            x[:, I_VALID] = 0.0
            faults = ['stale input'] * n
            self.counts['stale'] += 1
        else:
            io.fill(state, x, driver.fresh(state))
            faults = list(io.faults)
            for i, c in enumerate(core.params):
                if x[i, I_VALID] and c.velocity == 'given' and \
                        not math.isfinite(x[i, I_THETA_DOT]):
                    x[i, I_VALID], faults[i] = 0.0, 'no velocity (velocity = given)'
            if lost and self.timing == 'realtime':
                # The actuator applies 0 N m while the environment is lost: command the same
                # and hold the observers (as for stale input) so that they resume cleanly.
                x[:, I_VALID] = 0.0
                faults = ['environment lost'] * n
        x[:, I_TAU_REF] = tau_ref
        driver.elapsed(x, stamp_ns)
        taus = core.step(None, True)
        if any(faults) and not (stale or state is None or lost):
            self._warn_faults(faults)
        self.outputs.fill(core, tau_ref, x, faults, stamp_ns, state is None, lost, self.tick)
        cmd = io.publish(taus, stamp_ns, None if (stale or state is None) else state, step)
        self.outputs.publish()
        self.tick += 1
        self._rate.tick()
        return cmd

    def _warn_faults(self, faults) -> None:
        now = time.monotonic()
        for joint, fault in zip(self.joints, faults, strict=True):
            if fault:
                self.counts['faults'] += 1
                if now - self._warned[joint] >= _WARN_EVERY:
                    self._warned[joint] = now
                    self.get_logger().warn(f'{joint}: {fault}; commanding 0 N m for it')

    # ---------------------------------------------------------------- diagnostics
    def _diagnostics(self) -> list[Status]:
        rate, ticks, _ = self._rate.take()
        counts, self.counts = self.counts, dict.fromkeys(self.counts, 0)
        values = {'lifecycle': 'active' if self._active else
                  ('inactive' if self.core is not None else 'unconfigured'),
                  'ticks per second': rate, 'nominal rate [Hz]': 1.0 / self.period,
                  'stale ticks': counts['stale'], 'joint input faults': counts['faults'],
                  'gain-scaled ticks': counts['scaled'],
                  'saturated': self.outputs.take_saturated() if self.core is not None else 0}
        level, message = OK, 'running' if self._active else values['lifecycle']
        for joint in self.joints:
            if joint not in self._verdicts:
                self._verdicts[joint] = self._verdict(joint, self._params(joint, {}))
            verdict = self._verdicts[joint]
            values[f'{joint} passive (continuous)'] = _yes(verdict and verdict.passive)
            values[f'{joint} passive (sampled {1 / self.period:g} Hz)'] = _yes(
                verdict and verdict.sampled.passive)
            if verdict is not None and not verdict.passive:
                level, message = ERROR, (f'{joint}: runs a non-passive MR-FOB setting '
                                         f'({verdict.reason})')
            elif verdict is not None and verdict.warning and level == OK:
                level, message = WARN, f'{joint}: {verdict.warning}'
        if level == OK and (counts['stale'] or counts['faults']):
            level, message = WARN, (f'{counts["stale"]} stale ticks, {counts["faults"]} joint '
                                    'input faults in the last second')
        return [Status(level, 'controller', message, values)]


def _yes(flag) -> str:
    return 'n/a (not an MR-FOB)' if flag is None else ('yes' if flag else 'no')


def main(args=None) -> None:
    """Run the controller node."""
    run_node(ControllerNode, args)


if __name__ == '__main__':
    main()
