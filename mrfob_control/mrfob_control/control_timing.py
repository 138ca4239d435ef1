"""When the controller ticks: on wall time (real time) or when a step's inputs are in (lockstep).

The controller node (:mod:`mrfob_control.controller_node`) is I/O around
:class:`~mrfob_control.core.joints.JointControllers` plus one of these two drivers, which
decide when a tick runs and with which elapsed times (``I_DT``, ``I_DT_SAMPLE``, ``I_RESUME``,
``I_GAIN_CUT``: the kernel's inputs of :mod:`mrfob_control.core.compensation`):

- :class:`RealtimeControl`: a tick every period of wall time
  (:mod:`mrfob_control.ros.realtime`, ``trigger = timer``), or on each new state with the
  period as watchdog (``trigger = state``). Each tick integrates the time that really elapsed
  since that joint's last update (a missed period is not one period); no state for
  ``stale_periods`` periods gives zero torque and ``stale_input``; when the commands are held
  longer than ``gain_scale_interval`` (the time-weighted mean of the recent intervals between
  ticks), P, D and omega_q are scaled down as 1/hold, so a starved loop degrades instead of
  going unstable
  (:func:`~mrfob_control.core.compensation.gain_scale`); a state stamped earlier than the
  newest one received (delayed) is dropped.
- :class:`LockstepControl`: the tick at t_k runs once the state stamped t_k (and, with
  ``wait_for_reference``, the reference of step k) are in
  (:class:`~mrfob_control.ros.lockstep.LockstepDriver`); a re-sent state is answered with the
  same command.
"""

from __future__ import annotations

import math
import time

from mrfob_control.core.compensation import (
    CommandHold,
    gain_scale,
    I_DT,
    I_DT_SAMPLE,
    I_GAIN_CUT,
    I_RESUME,
    I_VALID,
)
from mrfob_control.ros.lockstep import LockstepDriver
from mrfob_control.ros.realtime import every
from mrfob_control.ros.timing import NewestSample

__all__ = ['LockstepControl', 'RealtimeControl']

_MIN_DT = 1e-6  # [s] two ticks closer than this (a burst of states) count as this far apart
# [s] memory of the hold measure (CommandHold): one preempted tick (3 ms on this shared
# machine, several times a second) must not scale the gains; a longest-interval peak with
# this memory kept them scaled on a quarter of all ticks.
_HOLD_MEMORY = 0.1
_WARN_SCALED_EVERY = 10.0  # [s] at most one line about scaled gains


class RealtimeControl:
    """The controller's real-time driver (see the module docstring)."""

    timing = 'realtime'

    def __init__(self, node) -> None:
        self.node = node
        self.tau_ref = [0.0] * len(node.joints)
        self._warned_scaled = -math.inf
        self._scaled_since = [0, 0.0, 1.0]  # scaled ticks, longest hold [s], lowest s
        self.reset()
        self._task = every(node, node.period, self.on_timer)

    def reset(self) -> None:
        """Forget the inputs and the timing (activate)."""
        n = len(self.node.joints)
        self.state = NewestSample()  # newest state
        self._last_update_ns = [None] * n  # per joint [ns, system time]
        self._last_sample_ns = [None] * n  # per joint [ns, state stamps]
        self._last_tick_ns = None  # [ns, system time] the last tick, any joint valid
        self._hold = CommandHold(self.node.period, _HOLD_MEMORY)  # for the gain scale
        self._last_state_ns = -1  # stamp of the newest state used [ns]

    def stop(self) -> None:
        """Stop ticking (cleanup)."""
        self._task.cancel()

    def on_reference(self, msg) -> None:
        """Hold the newest reference."""
        _, values = self.node.io.reference(msg)
        if len(values) == len(self.node.joints):
            self.tau_ref = list(values)

    def on_state(self, msg) -> None:
        """Keep the newest state (and tick on it with trigger = state)."""
        node = self.node
        io = node.io
        state = io.read(msg)
        if state is None:
            return
        stamp_ns = io.stamp_ns(state)
        # A delayed state (older stamp than the newest) must not replace a newer one: the
        # jump back in tau_e would kick the D term (no torque spike from a burst). The
        # joint_state profile flags it instead (a robot's states must not go backwards).
        if not self.state.offer_ns(stamp_ns, state, time.monotonic()):
            if node.interface != 'joint_state':
                return
            self.state.value = state
        else:
            io.received(state, stamp_ns)
        if node.trigger == 'state' and node.active:
            node.compute(self.tau_ref, state, time.time_ns(), stale=False)

    def on_timer(self) -> None:
        """Tick (trigger = timer), or flag a stale input (trigger = state)."""
        node = self.node
        if not node.active:
            return
        stale = (not self.state.received
                 or self.state.age(time.monotonic()) > node.stale_periods * node.period)
        if node.trigger == 'state' and not stale:
            return  # the states drive the ticks; the timer only watches for their absence
        node.compute(self.tau_ref, self.state.value, time.time_ns(), stale)

    def fresh(self, state) -> bool:
        """Whether ``state`` is newer than the last state used (remembered as used)."""
        stamp = self.node.io.stamp_ns(state)
        fresh = stamp > self._last_state_ns
        self._last_state_ns = max(stamp, self._last_state_ns)
        return fresh

    def elapsed(self, x, now_ns: int) -> None:
        """Write each joint's time since its last update [s] into ``x`` (I_DT, I_DT_SAMPLE).

        dt is the time that really elapsed since that joint last ran (a missed timer period
        is not one period), and dt_sample the time between the stamps of the states used
        then and now (no stamp: dt). The observer and the velocity estimator integrate and
        difference the measurements over dt_sample (the PD tau_e too, tau_ref on dt; see
        controller_step): a state that arrives late, or a tick that finds no new state, is
        then not read as friction (with dt, a velocity change that reached the controller
        one tick late entered tau_frc_hat as J_r omega_q delta(theta')). A joint that did not
        run for longer than its input may be stale resumes as after a hold (I_RESUME): the
        controller was starved, and integrating the whole gap at once put 14 N m into
        tau_frc_hat after 33 ms without a tick (``tests/control/test_elapsed_time.py``).
        The gains are scaled (I_GAIN_CUT, :func:`~mrfob_control.core.compensation.
        gain_scale`) by the hold the loop runs under (:class:`~mrfob_control.core.compensation.
        CommandHold` of the intervals between this node's ticks, valid or not): how long, on
        average over the last 0.1 s, the actuator held a command because the controller did
        not run. With trigger = timer a pause of the states is not a hold: the timer's stale
        ticks send 0 N m meanwhile (with trigger = state, states further apart than
        gain_scale_interval are: the command is held that long).
        """
        node = self.node
        sample_ns = self._last_state_ns if self._last_state_ns > 0 else None
        period = node.period
        gap = node.stale_periods * period
        held = period if self._last_tick_ns is None else \
            max((now_ns - self._last_tick_ns) * 1e-9, _MIN_DT)
        self._last_tick_ns = now_ns
        hold = self._hold.update(held)
        bound = node.gain_scale_interval
        s = gain_scale(hold, max(bound, period) if bound > 0.0 else 0.0)
        if s < 1.0 and x[:, I_VALID].any():
            node.counts['scaled'] += 1
            self._warn_scaled(hold, s)
        last, last_sample = self._last_update_ns, self._last_sample_ns
        for i in range(len(last)):
            if x[i, I_VALID]:
                x[i, I_DT] = period if last[i] is None else \
                    max((now_ns - last[i]) * 1e-9, _MIN_DT)
                last[i] = now_ns
                if sample_ns is None or last_sample[i] is None:
                    x[i, I_DT_SAMPLE] = x[i, I_DT]
                else:
                    x[i, I_DT_SAMPLE] = max((sample_ns - last_sample[i]) * 1e-9, _MIN_DT)
                last_sample[i] = sample_ns
                x[i, I_RESUME] = 1.0 if max(x[i, I_DT], x[i, I_DT_SAMPLE]) > gap else 0.0
                x[i, I_GAIN_CUT] = 1.0 - s

    def _warn_scaled(self, hold: float, s: float) -> None:
        # One line per _WARN_SCALED_EVERY with what happened since the last: under load the
        # scaling goes on for minutes, and a line a second buried the other messages.
        w = self._scaled_since
        w[0], w[1], w[2] = w[0] + 1, max(w[1], hold), min(w[2], s)
        now = time.monotonic()
        if now - self._warned_scaled >= _WARN_SCALED_EVERY:
            first = self._warned_scaled == -math.inf
            self._warned_scaled = now
            node = self.node
            node.get_logger().warn(
                f'{w[0]} tick(s) with P, D and omega_q scaled'
                f'{"" if first else f" in the last {_WARN_SCALED_EVERY:g} s"}, down to '
                f'{w[2]:.2g} x: commands held {w[1] * 1e3:.1f} ms on average (period '
                f'{node.period * 1e3:g} ms, gain_scale_interval '
                f'{node.gain_scale_interval * 1e3:g} ms; a '
                'controller short of CPU, or with trigger = state states that far apart)')
            self._scaled_since = [0, 0.0, 1.0]


class LockstepControl:
    """The controller's lockstep driver (see the module docstring)."""

    timing = 'lockstep'

    def __init__(self, node) -> None:
        self.node = node
        self.tau_ref = [0.0] * len(node.joints)
        self.reset()

    def reset(self) -> None:
        """Start over at step 0 (activate)."""
        needs = ('state', 'reference') if self.node.wait_for_reference else ('state',)
        self.join = LockstepDriver(needs, self._tick, self._repeat)

    def stop(self) -> None:
        """Nothing runs on its own in lockstep."""

    @property
    def last_step(self) -> int:
        """Index k of the last computed tick (-1 before the first)."""
        return self.join.last.step

    def on_reference(self, msg) -> None:
        """Keep the reference of its step (held for later steps without one)."""
        k, values = self.node.io.reference(msg)
        if k is not None and len(values) == len(self.node.joints):
            self.join.offer('reference', k, list(values))

    def on_state(self, msg) -> None:
        """Take the state of its step; a re-sent one is answered with the same command."""
        io = self.node.io
        state = io.read(msg)
        if state is None:
            return
        k = self.node.clock.index(io.stamp_ns(state))
        if k > self.join.next_step:
            # The actuator is ahead: this controller started mid-run (or its tick timed out
            # there): take up the run at this step.
            self.join.drop_until(k)
        self.join.offer('state', k, state)

    def _tick(self, k: int, inputs: dict):
        node = self.node
        if not node.active:
            return None
        self.tau_ref = inputs.get('reference', self.tau_ref)
        return node.compute(self.tau_ref, inputs['state'], node.clock.ns(k), stale=False,
                            step=k)

    def _repeat(self, name, value, reply) -> None:
        if name != 'state' or reply is None:
            return
        node = self.node
        node.io.republish(reply)  # the actuator re-sent: answer again
        if node.io.environment_lost(value) and node.outputs.flag_environment_lost():
            node.get_logger().warn('lockstep: the actuator reports environment_lost')

    @staticmethod
    def fresh(state) -> bool:
        """Lockstep: every state is used once (the exact loop: the command is applied)."""
        return False

    def elapsed(self, x, now_ns: int) -> None:
        """Every tick is one period (the exact offline loop)."""
        x[:, I_DT] = x[:, I_DT_SAMPLE] = self.node.period
        x[:, I_RESUME] = x[:, I_GAIN_CUT] = 0.0
