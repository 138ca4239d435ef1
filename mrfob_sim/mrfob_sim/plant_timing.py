"""When the simulated plant advances: on wall time (real time) or on messages (lockstep).

The actuator node (:mod:`mrfob_sim.actuator_node`) is I/O around its joints' plant
(:class:`~mrfob_sim.core.joints.PlantJoints`) plus one of these two drivers; the arm node
(:mod:`mrfob_sim.arm_node`) is the same around the MuJoCo arm (through
:class:`~mrfob_sim.core.arm.joints.ArmJoints`, the same advance/step interface), its surface
part of its plant as a linked environment is:

- :class:`RealtimePlant`: every period of wall time (:mod:`mrfob_control.ros.realtime`) it
  integrates the wall time elapsed since the plant's time (:mod:`mrfob_sim.plant_clock`), so
  the plant keeps wall time however late the tick comes. Over that interval each command
  applies from the RK4 step after its arrival (a driver applies a command when it comes, not
  from the start of an interval the tick was late for), until ``command_timeout`` after the
  newest arrival (and, apart, once the environment was heard from, until
  ``environment_timeout`` after its newest state), then 0 N m: the cut falls where a watchdog
  would cut, on arrival time, whenever the tick runs. The state's tau_m is the mean applied
  over the interval.
- :class:`LockstepPlant`: the node owns ``/clock``. It publishes the state at t_k and
  ``/clock`` = t_k, then advances to t_(k+1) once the controller's command for step k (and,
  apart, every joint's environment state stamped t_(k+1)) are in
  (:class:`~mrfob_control.ros.lockstep.LockstepDriver`). Waiting longer than
  ``lockstep_resend`` re-sends the state; no command within ``lockstep_timeout`` (wall time)
  runs that period at zero torque, flagged, once a controller has been heard from; no
  environment state within it flags ``environment_lost`` (time stands still). ``duration``
  ends the run: the last state is re-sent until the controller answered it.
"""

from __future__ import annotations

import math
import time

import numpy as np

from mrfob_control.ros.lockstep import LockstepDriver
from mrfob_control.ros.realtime import every
from mrfob_control.ros.timing import set_stamp, StepClock
from mrfob_control.ros.wire import create_fast_publisher
from mrfob_sim.core.integrator import n_substeps
from mrfob_sim.plant_clock import MAX_EXTRAPOLATION, PlantClock
from rosgraph_msgs.msg import Clock

__all__ = ['LockstepPlant', 'PlantNode', 'RealtimePlant']


class PlantNode:
    """What the plant nodes (actuator, arm) share around their driver (a mixin of the node).

    :meth:`take_timing` reads the timing parameters both declare; ``finished`` and ``step``
    report the driver's run.
    """

    def take_timing(self, p) -> None:
        """Set the node's timing from its declared parameter values ``p``."""
        self.timing = p['timing']
        self.publish_ground_truth = p['publish_ground_truth']
        self.wait_for_subscribers = p['wait_for_subscribers']
        self.start_delay = p['start_delay']
        self.duration = p['duration']
        self.clock = StepClock.from_rate(p['rate_hz'])
        self.period = self.clock.period
        self.h = p['h']
        self.n_sub = n_substeps(self.period, self.h)

    @property
    def finished(self) -> bool:
        """Lockstep: the run reached ``duration``, its last tick is out (the process may exit)."""
        return self.timing == 'lockstep' and self.driver.finished

    @property
    def step(self) -> int:
        """Lockstep: index k of the current sample t_k; realtime: ticks so far."""
        return self.driver.step if self.timing == 'lockstep' else self.driver.ticks


class RealtimePlant:
    """The actuator's real-time driver (see the module docstring)."""

    timing = 'realtime'

    def __init__(self, node) -> None:
        self.node = node
        n = len(node.joints)
        self.clock = PlantClock(node.h, node.catch_up_limit)
        self.cmd_values = np.zeros(n)  # the newest command, clamped [N m]
        self.cmd_saturated = np.zeros(n, dtype=bool)
        self.cmd_arrival = -math.inf  # its arrival [ns, system time]
        self.cmd_stamp = -1  # its stamp [ns] (mrfob profile: newer stamps only)
        self.loop_latency = math.nan  # of the newest command this period [s]
        # The command in force at the plant's time, and the arrivals since: (ns, values, sat)
        self._at_t0 = (self.cmd_values.copy(), self.cmd_saturated.copy())
        self._arrivals: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._starts = np.zeros(8, dtype=np.int64)
        self._taus = np.zeros((8, n))
        self._sats = np.zeros((8, n), dtype=bool)
        self._n_on = np.zeros(n, dtype=np.int64)
        self.timed_out = False
        self.env_lost = False
        self.ticks = 0
        self._task = every(node, node.period, self.tick)

    def stop(self) -> None:
        """Stop ticking (the node is destroyed)."""
        self._task.cancel()

    def on_command(self, values: np.ndarray, saturated: np.ndarray, now_ns: int) -> None:
        """Take a command (clamped values) that arrived at ``now_ns``; it applies from there."""
        self.cmd_values, self.cmd_saturated, self.cmd_arrival = values, saturated, now_ns
        self._arrivals.append((now_ns, values, saturated))

    def _pieces(self, t0: int, n: int) -> int:
        """Fill the piece arrays (start step, torques, clamped) from the arrivals; return m."""
        arrivals, h_ns = self._arrivals, self.clock.h_ns
        if len(arrivals) + 1 > len(self._starts):
            size = 2 * (len(arrivals) + 1)
            self._starts = np.zeros(size, dtype=np.int64)
            self._taus = np.zeros((size, self._taus.shape[1]))
            self._sats = np.zeros((size, self._taus.shape[1]), dtype=bool)
        starts, taus, sats = self._starts, self._taus, self._sats
        starts[0], (taus[0], sats[0]) = 0, self._at_t0
        m = 1
        for arrival, values, sat in arrivals:
            k = min(n, max(0, -((t0 - arrival) // h_ns)))  # ceil((arrival - t0) / h)
            if k != starts[m - 1]:
                starts[m] = k
                m += 1
            taus[m - 1], sats[m - 1] = values, sat
        arrivals.clear()
        self._at_t0 = (self.cmd_values, self.cmd_saturated)
        return m

    def _saturated(self, j: int, pieces: int, n_on: int) -> bool:
        """Whether the last piece that applied torque to joint j was clamped."""
        last = -1
        for i in range(pieces):
            if self._starts[i] < n_on:
                last = i
        return last >= 0 and bool(self._sats[last, j])

    def tick(self) -> None:
        """Integrate the wall time elapsed since the plant's time; publish the states."""
        node = self.node
        now_ns = time.time_ns()
        clock = self.clock
        if not clock.started:
            clock.start(now_ns)
            return
        n = clock.due(now_ns)
        if n == 0:
            return
        t0, h_ns = clock.t_ns, clock.h_ns
        node.check_writers(now_ns)
        cut_cmd = self.cmd_arrival + node.command_timeout * 1e9
        if node.cmd_dead_ns is not None:  # its writer died: cut from when that was known
            cut_cmd = min(cut_cmd, node.cmd_dead_ns)
        # The flags say the whole interval ran at 0 N m (ActuatorState): the first interval
        # after a cut still applied the command up to the cut (its mean is tau_m).
        self.timed_out = cut_cmd <= t0
        latency, self.loop_latency = self.loop_latency, math.nan
        pieces = self._pieces(t0, n)
        plant, n_on, any_lost, timed_out_env = node.plant, self._n_on, False, False
        lost = [False] * len(node.joints)
        for j, joint in enumerate(node.joints):
            cut = cut_cmd
            if node.linked is None:
                cut_env = (joint.env_in.arrival + node.environment_timeout * 1e9
                           if joint.env_in.received else math.inf)
                if joint.env_dead_ns is not None:
                    cut_env = min(cut_env, joint.env_dead_ns)
                timed_out_env |= cut_env <= t0 and joint.env_dead_ns is None
                lost[j] = cut_env <= t0
                cut = min(cut, cut_env)
                q, q_dot, stamp_ns = joint.env_in.value
                plant.partner[j, 0], plant.partner[j, 1] = q, q_dot
                plant.age0[j] = -1.0 if stamp_ns is None else max(t0 - stamp_ns, 0) * 1e-9
            n_on[j] = 0 if cut <= t0 else min(n, -((t0 - cut) // h_ns))
        any_lost = any(lost)
        node.before_advance(n * clock.h)
        plant.advance(self._taus, self._starts, pieces, n, n_on, MAX_EXTRAPOLATION)
        node.publish_truth(t0)
        clock.advance(n)
        stamp = clock.t_ns
        node.publish_states(stamp, [(self.timed_out, self._saturated(j, pieces, n_on[j]),
                                     lost[j]) for j in range(len(node.joints))], latency,
                            t_rel=n * clock.h)
        node.after_advance(n * clock.h, stamp)
        self.env_lost = any_lost
        if timed_out_env:  # (a dead writer was warned about when it was known)
            node.get_logger().warn('no environment state for more than '
                                   f'{node.environment_timeout} s; applying 0 N m',
                                   throttle_duration_sec=1.0)
        self.ticks += 1
        node.rate.tick()


class LockstepPlant:
    """The actuator's lockstep driver (see the module docstring)."""

    timing = 'lockstep'

    def __init__(self, node) -> None:
        self.node = node
        self.step = 0  # index k of the current sample t_k = k T
        self.finished = False  # the run is over: the process may exit
        self.at_end = False  # t_k = duration published; waiting for its command
        self.timed_out = False
        self.env_lost = False
        self.started = False
        self.controller_seen = False
        self._ready_at = None
        self._waiting_since = time.monotonic()
        self._last_sent = 0.0
        self._env: dict[int, dict] = {}  # apart: step index -> {joint: (q, q_dot)}
        self._taus = np.zeros(len(node.joints))
        self._clock_pub = create_fast_publisher(node, Clock, '/clock', node.qos)
        self._clock_msg = Clock()
        self._join = self._new_join()
        self._timer = node.create_timer(min(node.lockstep_resend, node.lockstep_timeout) / 2,
                                        self._watchdog)

    def _new_join(self) -> LockstepDriver:
        # Step k runs on the command of step k and, apart, the environment at t_(k+1).
        needs = ('command',) if self.node.linked is not None else ('command', 'environment')
        join = LockstepDriver(needs, self._advance)
        join.drop_until(self.step)
        return join

    def relink(self) -> None:
        """Follow a change of the coupling (linked or apart): what a step waits for."""
        self._join = self._new_join()
        if self.node.linked is not None and self.step not in self._env:
            self._env[self.step] = None  # in memory: the environment is always in

    def stop(self) -> None:
        """Stop the watchdog (the node is destroyed)."""
        self.node.destroy_timer(self._timer)

    def on_command(self, k: int, values: np.ndarray, saturated: np.ndarray) -> None:
        """Take the controller's command for step k (clamped, and which joints were)."""
        self.controller_seen = True
        if self.at_end:
            # The controller answered the last state: it has it, and its last tick is out.
            self.finished = self.finished or k == self.step
            return
        self._join.offer('command', k, (values, saturated))

    def on_environment(self, joint: str, k: int, q: float, q_dot: float) -> None:
        """Apart: joint's environment state stamped t_k."""
        if k < self.step:
            return
        slot = self._env.setdefault(k, {})
        slot[joint] = (q, q_dot)
        if self._complete(k):
            if k == 0:
                self._maybe_start()
            elif self.started:
                self._join.offer('environment', k - 1, True)

    def _complete(self, k: int) -> bool:
        slot = self._env.get(k, {})
        return slot is None or len(slot) == len(self.node.joints)

    def _maybe_start(self) -> None:
        """Start the run: environment states 0 in, enough subscribers, start delay over."""
        node = self.node
        if self.started or not (node.linked is not None or self._complete(0)):
            return
        if node.subscribers() < node.wait_for_subscribers:
            return
        now = time.monotonic()
        if self._ready_at is None:
            self._ready_at = now
        if now - self._ready_at < node.start_delay:
            return
        self.started = True
        self._publish()
        if node.linked is None and self._complete(1):
            self._join.offer('environment', 0, True)

    def _advance(self, k: int, inputs: dict) -> None:
        """Step k -> k + 1 with the command of step k (called by the join)."""
        values, saturated = inputs['command']
        for joint, sat in zip(self.node.joints, saturated, strict=True):
            joint.saturated = bool(sat)
        self._step(values, timed_out=False)

    def _step(self, taus, timed_out: bool) -> None:
        node, k = self.node, self.step
        plant = node.plant
        self.timed_out, self.env_lost = timed_out, False
        if node.linked is None:
            env = self._env[k]
            for j, joint in enumerate(node.joints):
                plant.partner[j] = env[joint.name]
                plant.age0[j] = -1.0
        self._taus[:] = taus
        node.before_advance(node.period)
        plant.step(self._taus, node.n_sub)
        node.publish_truth(node.clock.ns(k))
        self.step = k + 1
        self._env.pop(k, None)
        if node.linked is not None:
            self._env[self.step] = None
        self._waiting_since = time.monotonic()
        node.after_advance(node.period, node.clock.ns(self.step))
        self._publish()
        if node.duration > 0.0 and self.step * node.period >= node.duration - 1e-9 * node.period:
            self.at_end = True
        elif node.linked is None and self._complete(self.step + 1):
            self._join.offer('environment', self.step, True)

    def _publish(self) -> None:
        node = self.node
        stamp_ns = node.clock.ns(self.step)
        env = self._env.get(self.step)
        flags = (self.timed_out, False, self.env_lost)
        node.publish_states(stamp_ns, [(flags[0], joint.saturated, flags[2]) for joint in
                                       node.joints], math.nan,
                            q=None if env is None else [env[j.name][0] for j in node.joints])
        set_stamp(self._clock_msg.clock, stamp_ns)
        self._clock_pub.publish(self._clock_msg)
        self._last_sent = time.monotonic()

    def _watchdog(self) -> None:
        node = self.node
        if not self.started:
            self._maybe_start()
            return
        if self.finished:
            return
        now = time.monotonic()
        waited = now - self._waiting_since
        t_k = self.step * node.period
        if self.at_end:
            # Exiting right after the last publish can lose that message (the writer goes
            # away before delivery) and with it the controller's last tick: re-send it.
            if waited > node.lockstep_timeout:
                node.get_logger().warn(
                    f'lockstep: no command for the last state t = {t_k:.4f} s '
                    f'within {node.lockstep_timeout} s; ending the run anyway')
                self.finished = True
            elif now - self._last_sent > node.lockstep_resend:
                self._publish()
            return
        env_next = node.linked is not None or self._complete(self.step + 1)
        if self.controller_seen and waited > node.lockstep_timeout and env_next and \
                not self._join.pending(self.step).get('command'):
            node.get_logger().warn(f'lockstep: no command for t = {t_k:.4f} s '
                                   f'within {node.lockstep_timeout} s; applying 0 N m')
            for joint in node.joints:
                joint.saturated = False
            self._join.drop_until(self.step + 1)
            self._step(np.zeros(len(node.joints)), timed_out=True)
        elif now - self._last_sent > node.lockstep_resend:
            # No environment state t_(k+1) within lockstep_timeout: flag it on the re-sent
            # state; simulation time stands still until the environment answers.
            if not env_next and waited > node.lockstep_timeout:
                if not self.env_lost:
                    node.get_logger().warn(
                        f'lockstep: no environment state for t = '
                        f'{(self.step + 1) * node.period:.4f} s within '
                        f'{node.lockstep_timeout} s; waiting (environment_lost)')
                self.env_lost = True
            self._publish()
