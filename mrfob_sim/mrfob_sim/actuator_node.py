"""Simulated series-elastic actuator node: eq. (1) with friction, spring and torque limit.

    J_m theta'' = tau_m - tau_e - tau_frc,   tau_e = k (theta - q)

The node integrates theta, theta' (RK4 sub-steps of ``h`` per control period, the latest torque
command held), forms the spring torque from the environment's published q, q' (split coupling,
see :mod:`mrfob_sim.core.integrator`), clamps the command to +-``tau_max`` and falls back to
zero torque when commands stop. It publishes ``actuator_state`` at every period and
``sim_ground_truth`` (true friction torque and dissipated energy, eq. 19) for each period.

Timing (parameter ``timing``):

- ``realtime``: a wall-clock timer at ``rate_hz``; a command older than ``command_timeout``
  is replaced by zero torque (flagged ``command_timeout``); once the environment has been
  heard from, an environment state older than ``environment_timeout`` also gives zero torque
  (flagged ``environment_lost``). Commands and environment states stamped earlier than the
  newest one received (delayed) are dropped.
- ``lockstep``: the node owns ``/clock``. It publishes the state at t_k and ``/clock`` = t_k,
  then advances to t_(k+1) only once the controller's command stamped t_k and the
  environment's state stamped t_(k+1) have arrived. Waiting longer than ``lockstep_resend``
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

from mrfob_interfaces.msg import ActuatorState, EnvironmentState, SimGroundTruth, TorqueCommand
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.friction import FRICTION_MODELS, friction_from_preset, TABLE_I
from mrfob_sim.core.integrator import COUPLINGS, DEFAULT_DT
from mrfob_sim.core.plant import ActuatorSim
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
from rosgraph_msgs.msg import Clock

# Friction overrides: name -> unit. NaN ones come from the preset (Table I column).
_FRICTION_OVERRIDES = {
    'f_m': 'viscous friction f_m [N m s/rad]',
    'f_c': 'Coulomb friction f_c [N m]',
    'f_s': 'stiction f_s [N m]',
    'v_s': 'Stribeck velocity v_s [rad/s]',
    'sigma_0': 'LuGre bristle stiffness sigma_0 [N m/rad]',
    'sigma_1': 'LuGre bristle damping sigma_1 [N m s/rad]',
    'v_eps': 'regularisation width of sgn(theta_dot) [rad/s]',
}


class ActuatorNode(Node):
    """Publish ``actuator_state``, ``sim_ground_truth`` (and ``/clock`` in lockstep)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('actuator', **kwargs)
        self.timing = declare_choice(self, 'timing', 'realtime', MODES,
                                     'realtime: wall-clock timer; lockstep: owns /clock and '
                                     'steps when command and environment state arrived',
                                     read_only=True)
        rate_hz = declare_float(self, 'rate_hz', 2000.0, 'control period rate [Hz]', 1.0, 1e5,
                                read_only=True)
        h = declare_float(self, 'h', DEFAULT_DT, 'RK4 integration step [s]; the control '
                          'period must be a multiple of it', 1e-7, 1e-1, read_only=True)
        J_m = declare_float(self, 'J_m', TABLE_I['validation']['J_m'],
                            'actuator inertia J_m [kg m^2]', 1e-9, 1e6, read_only=True)
        k = declare_float(self, 'k', TABLE_I['validation']['k'],
                          'series spring stiffness k [N m/rad]', 1e-6, 1e9, read_only=True)
        self.tau_max = declare_float(self, 'tau_max', 50.0, 'motor torque limit |tau_m| <= '
                                     'tau_max [N m]', 1e-6, 1e6)
        model = declare_choice(self, 'friction_model', 'stribeck', FRICTION_MODELS,
                               'friction model of the simulated motor', read_only=True)
        preset = declare_choice(self, 'friction_preset', 'validation', tuple(TABLE_I),
                                'Table I column the friction parameters come from',
                                read_only=True)
        overrides = {}
        for name, unit in _FRICTION_OVERRIDES.items():
            # NaN, not an unset parameter: one unset parameter makes rclpy's get_parameters
            # service answer nothing for the whole request (ros2 param dump fails).
            value = self.declare_parameter(
                'friction.' + name, math.nan,
                ParameterDescriptor(type=ParameterType.PARAMETER_DOUBLE, read_only=True,
                                    description=unit + '; NaN: from friction_preset')).value
            if not math.isnan(value):
                overrides[name] = value
        coupling = declare_choice(self, 'coupling', 'split_extrapolate',
                                  [c for c in COUPLINGS if c != 'monolithic'],
                                  'how the spring torque is formed from the partner value '
                                  '(must match the environment node)', read_only=True)
        self.command_timeout = declare_float(
            self, 'command_timeout', 0.01, 'realtime: zero torque when the newest command is '
            'older than this [s]', 1e-4, 10.0)
        # Issue 7: a lost environment node must be flagged and fail safe (not stepped against
        # a frozen q); realtime only, lockstep waits for the environment state anyway.
        self.environment_timeout = declare_float(
            self, 'environment_timeout', 0.05, 'realtime: once an environment state was '
            'received, zero torque and environment_lost when the newest one is older than '
            'this [s]', 1e-4, 10.0)
        self.lockstep_resend = declare_float(
            self, 'lockstep_resend', 0.05, 'lockstep: re-send the state after waiting this long '
            '(wall time) [s]', 1e-3, 10.0)
        self.lockstep_timeout = declare_float(
            self, 'lockstep_timeout', 5.0, 'lockstep: run the period at zero torque when no '
            'command came within this wall time [s]; simulation time stands still meanwhile, '
            'so a long wait costs no physics, while a short one can fire on a merely slow, '
            'overloaded executor and make the run differ', 1e-3, 60.0)
        self.publish_ground_truth = self.declare_parameter(
            'publish_ground_truth', True, ParameterDescriptor(
                type=ParameterType.PARAMETER_BOOL, read_only=True,
                description='publish sim_ground_truth (true friction torque and energy) for '
                'every period; false saves about a tenth of a lockstep step')).value
        self.wait_for_subscribers = declare_int(
            self, 'wait_for_subscribers', 0, 'lockstep: start only once actuator_state has '
            'this many subscribers (e.g. controller, environment, recorder) [1]', 0, 1000,
            read_only=True)
        self.start_delay = declare_float(
            self, 'start_delay', 0.0, 'lockstep: then wait this long before the first step, '
            'so that late subscribers are matched (wall time) [s]', 0.0, 60.0, read_only=True)
        self.duration = declare_float(self, 'duration', 0.0, 'lockstep: stop at this '
                                      'simulation time; 0 = run until stopped [s]', 0.0, 1e7,
                                      read_only=True)

        # Raises ValueError naming an override that does not apply to the model.
        self.friction = friction_from_preset(model, preset, **overrides)
        self.params = ActuatorParams(J_m=J_m, k=k)
        self.sim = ActuatorSim(self.params, self.friction, coupling=coupling, h=h)
        self.period = 1.0 / rate_hz
        self.period_ns = round(self.period * 1e9)

        qos = state_qos(self.timing)
        self._state_pub = self.create_publisher(ActuatorState, 'actuator_state', qos)
        self._truth_pub = self.create_publisher(SimGroundTruth, 'sim_ground_truth', qos)
        self.create_subscription(TorqueCommand, 'tau_m_cmd', self._on_command, qos)
        self.create_subscription(EnvironmentState, 'environment_state', self._on_environment,
                                 qos)
        declare_scheduling(self)  # before the validator: not a parameter it checks
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.k = 0  # index of the current sample t_k = k T
        self.finished = False  # the run is over: the process may exit
        self._at_end = False  # t_k = duration published; waiting for its command
        self._applied = 0.0  # torque applied over the last period [N m]
        self._timed_out = False
        self._saturated = False
        self._env_lost = False
        if self.timing == 'lockstep':
            self._clock_pub = self.create_publisher(Clock, '/clock', qos)
            self._env = {}  # step index -> (q, q_dot)
            self._cmd = {}  # step index -> commanded tau_m
            self._started = False
            self._ready_at = None
            self._controller_seen = False
            self._waiting_since = time.monotonic()
            self._last_sent = 0.0
            self.create_timer(min(self.lockstep_resend, self.lockstep_timeout) / 2,
                              self._watchdog)
        else:
            self._q = self._q_dot = 0.0
            self._cmd_value = 0.0
            self._cmd_time = -math.inf
            self._cmd_stamp = -1  # newest command stamp [ns]: older ones arrive late, dropped
            self._env_time = None  # monotonic time of the newest environment state [s]
            self._env_stamp = -1
            self._loop_latency = math.nan  # of the newest command this period [s]
            self.create_timer(self.period, self._tick_realtime)

    # ---------------------------------------------------------------- parameters
    def _validate(self, parameters) -> SetParametersResult:
        for p in parameters:
            reason = finite_or_reason(p.name, p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply(self, parameters) -> None:
        for p in parameters:
            if p.name in ('tau_max', 'command_timeout', 'environment_timeout',
                          'lockstep_resend', 'lockstep_timeout'):
                setattr(self, p.name, p.value)

    # ---------------------------------------------------------------- shared stepping
    def _clamp(self, tau: float) -> float:
        if not math.isfinite(tau):
            self.get_logger().error(f'non-finite torque command {tau}; applying 0 N m',
                                    throttle_duration_sec=1.0)
            return 0.0
        self._saturated = abs(tau) > self.tau_max
        return min(max(tau, -self.tau_max), self.tau_max)

    def _advance(self, tau: float, q: float, q_dot: float, stamp_ns: int) -> None:
        """Apply tau over one period from t_k (partner state q, q_dot at t_k); publish truth."""
        x = self.sim.x
        if self.publish_ground_truth:
            tau_e = self.params.k * (x[0] - q)
            truth = SimGroundTruth()
            truth.header.stamp = stamp_from_ns(stamp_ns)
            truth.tau_frc = float(self.friction.torque(x[1], x[4], tau - tau_e))
            truth.z = float(x[4])
            truth.e_frc = float(x[5])
            self._truth_pub.publish(truth)
        self.sim.step(tau, q, q_dot, self.period)
        self._applied = tau

    def _state_msg(self, stamp_ns: int, q: float) -> ActuatorState:
        x = self.sim.x
        msg = ActuatorState()
        msg.header.stamp = stamp_from_ns(stamp_ns)
        msg.theta, msg.theta_dot = float(x[0]), float(x[1])
        msg.tau_e = float(self.params.k * (x[0] - q))
        msg.tau_m = float(self._applied)
        msg.command_timeout = self._timed_out
        msg.saturated = self._saturated
        msg.environment_lost = self._env_lost
        msg.loop_latency = math.nan
        return msg

    # ---------------------------------------------------------------- realtime
    def _on_command(self, msg: TorqueCommand) -> None:
        if self.timing == 'lockstep':
            k = round(ns_from_stamp(msg.header.stamp) / self.period_ns)
            self._controller_seen = True
            if k >= self.k:
                self._cmd[k] = msg.tau_m
                self._try_advance()
            return
        # A delayed command (stamp older than the newest one) must not replace a newer one:
        # a burst of late messages would otherwise replay old torques (issue 7).
        stamp = ns_from_stamp(msg.header.stamp)
        if stamp < self._cmd_stamp:
            return
        self._cmd_stamp = stamp
        self._cmd_value = msg.tau_m
        self._cmd_time = time.monotonic()
        source = ns_from_stamp(msg.state_stamp)
        if source:
            self._loop_latency = (self.get_clock().now().nanoseconds - source) * 1e-9

    def _on_environment(self, msg: EnvironmentState) -> None:
        if self.timing == 'lockstep':
            k = round(ns_from_stamp(msg.header.stamp) / self.period_ns)
            if k >= self.k:
                self._env[k] = (msg.q, msg.q_dot)
                self._maybe_start()
                self._try_advance()
            return
        stamp = ns_from_stamp(msg.header.stamp)
        if stamp < self._env_stamp:  # delayed: keep the newer environment state
            return
        self._env_stamp = stamp
        self._q, self._q_dot = msg.q, msg.q_dot
        self._env_time = time.monotonic()

    def _tick_realtime(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        now = time.monotonic()
        self._timed_out = now - self._cmd_time > self.command_timeout
        # Environment lost (once heard from): zero torque, flagged; q, q_dot stay frozen.
        self._env_lost = (self._env_time is not None
                          and now - self._env_time > self.environment_timeout)
        if self._env_lost:
            self.get_logger().warn('no environment state for more than '
                                   f'{self.environment_timeout} s; applying 0 N m',
                                   throttle_duration_sec=1.0)
        tau = 0.0 if self._timed_out or self._env_lost else self._clamp(self._cmd_value)
        if self._timed_out or self._env_lost:
            self._saturated = False
        self._advance(tau, self._q, self._q_dot, now_ns - self.period_ns)
        self.k += 1
        state = self._state_msg(now_ns, self._q)
        state.loop_latency, self._loop_latency = self._loop_latency, math.nan
        self._state_pub.publish(state)

    # ---------------------------------------------------------------- lockstep
    def _publish_state(self) -> None:
        stamp_ns = self.k * self.period_ns
        self._state_pub.publish(self._state_msg(stamp_ns, self._env[self.k][0]))
        clock = Clock()
        clock.clock = stamp_from_ns(stamp_ns)
        self._clock_pub.publish(clock)
        self._last_sent = time.monotonic()

    def _maybe_start(self) -> None:
        """Start the run: environment state 0 in, enough subscribers, start delay over."""
        if self._started or 0 not in self._env:
            return
        if self._state_pub.get_subscription_count() < self.wait_for_subscribers:
            return
        now = time.monotonic()
        if self._ready_at is None:
            self._ready_at = now
        if now - self._ready_at < self.start_delay:
            return
        self._started = True
        self._publish_state()

    def _try_advance(self) -> None:
        k = self.k
        if self._at_end:
            # The controller answered the last state: it has it, and its last tick is out.
            self.finished = self.finished or k in self._cmd
            return
        if not self._started or k + 1 not in self._env or k not in self._cmd:
            return
        self._timed_out = self._env_lost = False
        self._step_lockstep(self._clamp(self._cmd[k]))

    def _step_lockstep(self, tau: float) -> None:
        k = self.k
        q, q_dot = self._env[k]
        self._advance(tau, q, q_dot, k * self.period_ns)
        self.k = k + 1
        self._env.pop(k, None)
        self._cmd.pop(k, None)
        self._waiting_since = time.monotonic()
        self._publish_state()
        if self.duration > 0.0 and self.k * self.period >= self.duration - 1e-9 * self.period:
            self._at_end = True

    def _watchdog(self) -> None:
        if not self._started:
            self._maybe_start()
            return
        if self.finished:
            return
        now = time.monotonic()
        waited = now - self._waiting_since
        if self._at_end:
            # Exiting right after the last publish can lose that message (the writer goes
            # away before delivery) and with it the controller's last tick: re-send it.
            if waited > self.lockstep_timeout:
                self.get_logger().warn(
                    f'lockstep: no command for the last state t = {self.k * self.period:.4f} s '
                    f'within {self.lockstep_timeout} s; ending the run anyway')
                self.finished = True
            elif now - self._last_sent > self.lockstep_resend:
                self._publish_state()
            return
        if self._controller_seen and self.k not in self._cmd \
                and waited > self.lockstep_timeout and self.k + 1 in self._env:
            self.get_logger().warn(f'lockstep: no command for t = {self.k * self.period:.4f} s '
                                   f'within {self.lockstep_timeout} s; applying 0 N m')
            self._timed_out, self._saturated, self._env_lost = True, False, False
            self._step_lockstep(0.0)
        elif now - self._last_sent > self.lockstep_resend:
            # No environment state t_(k+1) within lockstep_timeout: flag it on the re-sent
            # state (issue 7); simulation time stands still until the environment answers.
            if self.k + 1 not in self._env and waited > self.lockstep_timeout:
                if not self._env_lost:
                    self.get_logger().warn(
                        f'lockstep: no environment state for t = '
                        f'{(self.k + 1) * self.period:.4f} s within {self.lockstep_timeout} s;'
                        ' waiting (environment_lost)')
                self._env_lost = True
            self._publish_state()


def main(args=None) -> None:
    """Run the actuator node."""
    run_node(ActuatorNode, args)


if __name__ == '__main__':
    main()
