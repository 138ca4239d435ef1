"""Simulated series-elastic actuator node: eq. (1) with friction, spring and torque limit.

    J_m theta'' = tau_m - tau_e - tau_frc,   tau_e = k (theta - q)

The node integrates theta, theta' (RK4 sub-steps of ``h`` per control period, the latest torque
command held), forms the spring torque from the environment's published q, q' (split coupling,
see :mod:`mrfob_sim.core.integrator`), clamps the command to +-``tau_max`` and falls back to
zero torque when commands stop. It publishes ``actuator_state`` at every period and
``sim_ground_truth`` (true friction torque and dissipated energy, eq. 19) for each period.

Measurement noise (``noise.theta``, ``noise.theta_dot``, ``noise.tau_e`` > 0,
:mod:`mrfob_sim.core.sensor_noise`) is added to what ``actuator_state`` reports, as a real
encoder and torque sensor would; the physics keeps the exact state. The environment node then
must not take its coupling from the noisy ``actuator_state``: with noise on, the node also
publishes the exact state on ``sim_coupling`` (same stamps, same re-sends), and the environment
is started with ``-r actuator_state:=sim_coupling`` (``mrfob_tools.stack`` does this).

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

from mrfob_control.core.friction import friction_from_preset
from mrfob_control.core.limits import saturate
from mrfob_control.ros.parameters import add_named_validator, declare, reason, rejected
from mrfob_control.ros.runner import run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import NewestSample, state_qos, StepClock, StepMailbox, \
    stamp_from_ns, ns_from_stamp
from mrfob_interfaces.msg import ActuatorState, EnvironmentState, SimGroundTruth, TorqueCommand
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.integrator import X_E_FRC, X_THETA, X_THETA_DOT, X_Z
from mrfob_sim.core.plant import ActuatorSim
from mrfob_sim.core.sensor_noise import SensorNoise, SensorNoiseParams
from mrfob_sim.schemas import ACTUATOR, FRICTION_OVERRIDES, NOISE
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

# Settable parameters the node reads on each period.
_LIVE = ('tau_max', 'command_timeout', 'environment_timeout', 'lockstep_resend',
         'lockstep_timeout')


class ActuatorNode(Node):
    """Publish ``actuator_state``, ``sim_ground_truth`` (and ``/clock`` in lockstep)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('actuator', **kwargs)
        p = declare(self, ACTUATOR)
        self.timing = p['timing']
        for name in _LIVE:
            setattr(self, name, p[name])
        self.publish_ground_truth = p['publish_ground_truth']
        self.wait_for_subscribers = p['wait_for_subscribers']
        self.start_delay = p['start_delay']
        self.duration = p['duration']
        overrides = {n: p['friction.' + n] for n in FRICTION_OVERRIDES
                     if not math.isnan(p['friction.' + n])}
        # Raises ValueError naming an override that does not apply to the model.
        self.friction = friction_from_preset(p['friction_model'], p['friction_preset'],
                                             **overrides)
        self.params = ActuatorParams(J_m=p['J_m'], k=p['k'])
        self.sim = ActuatorSim(self.params, self.friction, coupling=p['coupling'], h=p['h'])
        self.clock = StepClock.from_rate(p['rate_hz'])
        self.period = self.clock.period
        self.noise = SensorNoise(SensorNoiseParams(**{n: p['noise.' + n] for n in NOISE},
                                                   seed=p['noise.seed']))

        qos = state_qos(self.timing)
        lockstep = self.timing == 'lockstep'
        self._state_pub = self.create_publisher(ActuatorState, 'actuator_state', qos)
        # The exact state for the simulated environment when actuator_state is noisy.
        self._coupling_pub = self.create_publisher(ActuatorState, 'sim_coupling', qos) \
            if self.noise.params.enabled else None
        self._truth_pub = self.create_publisher(SimGroundTruth, 'sim_ground_truth', qos)
        self.create_subscription(TorqueCommand, 'tau_m_cmd', self._on_command_lockstep
                                 if lockstep else self._on_command_realtime, qos)
        self.create_subscription(EnvironmentState, 'environment_state',
                                 self._on_environment_lockstep if lockstep
                                 else self._on_environment_realtime, qos)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.step = 0  # index k of the current sample t_k = k T
        self.finished = False  # the run is over: the process may exit
        self._at_end = False  # t_k = duration published; waiting for its command
        self._applied = 0.0  # torque applied over the last period [N m]
        self._timed_out = False
        self._saturated = False
        self._env_lost = False
        if lockstep:
            self._clock_pub = self.create_publisher(Clock, '/clock', qos)
            self._env = StepMailbox()  # step index -> (q, q_dot)
            self._cmd = StepMailbox()  # step index -> commanded tau_m
            self._started = False
            self._ready_at = None
            self._controller_seen = False
            self._waiting_since = time.monotonic()
            self._last_sent = 0.0
            self.create_timer(min(self.lockstep_resend, self.lockstep_timeout) / 2,
                              self._watchdog)
        else:
            self._env_in = NewestSample()  # (q, q_dot)
            self._env_in.value = (0.0, 0.0)
            self._cmd_in = NewestSample()  # commanded tau_m
            self._cmd_in.value = 0.0
            self._loop_latency = math.nan  # of the newest command this period [s]
            self.create_timer(self.period, self._tick_realtime)

    # ---------------------------------------------------------------- parameters
    def _validate(self, parameters) -> SetParametersResult:
        return rejected(reason(ACTUATOR, parameters))

    def _apply(self, parameters) -> None:
        for p in parameters:
            if p.name in _LIVE:
                setattr(self, p.name, p.value)

    # ---------------------------------------------------------------- shared stepping
    def _clamp(self, tau: float) -> float:
        if not math.isfinite(tau):
            self.get_logger().error(f'non-finite torque command {tau}; applying 0 N m',
                                    throttle_duration_sec=1.0)
            return 0.0
        self._saturated = abs(tau) > self.tau_max
        return saturate(tau, self.tau_max)

    def _advance(self, tau: float, q: float, q_dot: float, stamp_ns: int) -> None:
        """Apply tau over one period from t_k (partner state q, q_dot at t_k); publish truth."""
        x = self.sim.x
        if self.publish_ground_truth:
            tau_e = self.params.k * (x[X_THETA] - q)
            truth = SimGroundTruth()
            truth.header.stamp = stamp_from_ns(stamp_ns)
            truth.tau_frc = float(self.friction.torque(x[X_THETA_DOT], x[X_Z], tau - tau_e))
            truth.z = float(x[X_Z])
            truth.e_frc = float(x[X_E_FRC])
            self._truth_pub.publish(truth)
        self.sim.step(tau, q, q_dot, self.period)
        self._applied = tau

    def _state_msg(self, stamp_ns: int, q: float, exact: bool = False) -> ActuatorState:
        x = self.sim.x
        msg = ActuatorState()
        msg.header.stamp = stamp_from_ns(stamp_ns)
        theta, theta_dot = float(x[X_THETA]), float(x[X_THETA_DOT])
        tau_e = float(self.params.k * (x[X_THETA] - q))
        if not exact:
            theta, theta_dot, tau_e = self.noise.measure(stamp_ns, theta, theta_dot, tau_e)
        msg.theta, msg.theta_dot, msg.tau_e = theta, theta_dot, tau_e
        msg.tau_m = float(self._applied)
        msg.command_timeout = self._timed_out
        msg.saturated = self._saturated
        msg.environment_lost = self._env_lost
        msg.loop_latency = math.nan
        return msg

    def _publish_coupling(self, stamp_ns: int, q: float) -> None:
        if self._coupling_pub is not None:
            self._coupling_pub.publish(self._state_msg(stamp_ns, q, exact=True))

    # ---------------------------------------------------------------- realtime
    def _on_command_realtime(self, msg: TorqueCommand) -> None:
        # A delayed command (stamp older than the newest one) must not replace a newer one:
        # a burst of late messages would otherwise replay old torques.
        if not self._cmd_in.offer(msg.header.stamp, msg.tau_m, time.monotonic()):
            return
        source = ns_from_stamp(msg.state_stamp)
        if source:
            self._loop_latency = (self.get_clock().now().nanoseconds - source) * 1e-9

    def _on_environment_realtime(self, msg: EnvironmentState) -> None:
        # A delayed state (older stamp than the newest) keeps the newer environment state.
        self._env_in.offer(msg.header.stamp, (msg.q, msg.q_dot), time.monotonic())

    def _tick_realtime(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        now = time.monotonic()
        self._timed_out = self._cmd_in.age(now) > self.command_timeout
        # Environment lost (once heard from): zero torque, flagged; q, q_dot stay frozen.
        self._env_lost = (self._env_in.received
                          and self._env_in.age(now) > self.environment_timeout)
        if self._env_lost:
            self.get_logger().warn('no environment state for more than '
                                   f'{self.environment_timeout} s; applying 0 N m',
                                   throttle_duration_sec=1.0)
        tau = 0.0 if self._timed_out or self._env_lost else self._clamp(self._cmd_in.value)
        if self._timed_out or self._env_lost:
            self._saturated = False
        q, q_dot = self._env_in.value
        self._advance(tau, q, q_dot, now_ns - self.clock.period_ns)
        self.step += 1
        state = self._state_msg(now_ns, q)
        state.loop_latency, self._loop_latency = self._loop_latency, math.nan
        self._publish_coupling(now_ns, q)
        self._state_pub.publish(state)

    # ---------------------------------------------------------------- lockstep
    def _on_command_lockstep(self, msg: TorqueCommand) -> None:
        self._controller_seen = True
        if self._cmd.put(self.clock.step(msg.header.stamp), msg.tau_m, first=self.step):
            self._try_advance()

    def _on_environment_lockstep(self, msg: EnvironmentState) -> None:
        if self._env.put(self.clock.step(msg.header.stamp), (msg.q, msg.q_dot),
                         first=self.step):
            self._maybe_start()
            self._try_advance()

    def _publish_state(self) -> None:
        stamp_ns = self.clock.ns(self.step)
        q = self._env.get(self.step)[0]
        self._publish_coupling(stamp_ns, q)
        self._state_pub.publish(self._state_msg(stamp_ns, q))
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
        k = self.step
        if self._at_end:
            # The controller answered the last state: it has it, and its last tick is out.
            self.finished = self.finished or k in self._cmd
            return
        if not self._started or k + 1 not in self._env or k not in self._cmd:
            return
        self._timed_out = self._env_lost = False
        self._step_lockstep(self._clamp(self._cmd.get(k)))

    def _step_lockstep(self, tau: float) -> None:
        k = self.step
        q, q_dot = self._env.get(k)
        self._advance(tau, q, q_dot, self.clock.ns(k))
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
                and waited > self.lockstep_timeout and self.step + 1 in self._env:
            self.get_logger().warn(f'lockstep: no command for t = {t_k:.4f} s '
                                   f'within {self.lockstep_timeout} s; applying 0 N m')
            self._timed_out, self._saturated, self._env_lost = True, False, False
            self._step_lockstep(0.0)
        elif now - self._last_sent > self.lockstep_resend:
            # No environment state t_(k+1) within lockstep_timeout: flag it on the re-sent
            # state; simulation time stands still until the environment answers.
            if self.step + 1 not in self._env and waited > self.lockstep_timeout:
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
