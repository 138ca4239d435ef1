"""Reference source node: publishes the torque reference tau_ref(t) on ``tau_ref``.

The profile (constant, step, the paper's square wave, sine, chirp) comes from parameters
(:data:`mrfob_control.schemas.REFERENCE`) and can be changed while the node runs with
``ros2 param set``; a change is validated as a whole profile
(:class:`mrfob_control.core.reference.ReferenceProfile`) and rejected with its reason if invalid.
Timing (``timing``):

- ``realtime``: t [s] is measured on the node's clock from the first tick, so a profile
  always starts at its t = 0. Continuous profiles (sine, chirp) are published at ``rate_hz``;
  piecewise-constant ones (constant, step, square) when they change, just after the change,
  and every ``HEARTBEAT`` otherwise (the controller holds the last value): the paper's 0.2 Hz
  square wave needs 2 messages a second, not 2000.
- ``lockstep``: one sample per simulation step: every ``/clock`` message t_k (from the
  actuator node) is answered with tau_ref(t_k) stamped t_k, where t_k = k / ``rate_hz`` is
  computed exactly as the offline runner does (``rate_hz`` = the controller rate), so a
  lockstep run and an offline run see bit-identical references. A repeated clock message is
  answered with the same sample.
"""

from __future__ import annotations

from mrfob_control.core.reference import evaluate, next_change, ReferenceProfile
from mrfob_control.ros.parameters import add_named_validator, declare, reason, rejected
from mrfob_control.ros.runner import run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import (
    publisher_qos,
    LastReply,
    state_qos,
    StepClock,
)
from mrfob_control.schema import build
from mrfob_control.schemas import REFERENCE
from mrfob_interfaces.msg import TorqueReference
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

_PROFILE = tuple(p.name for p in REFERENCE.feeding())
HEARTBEAT = 0.05  # [s] longest gap between two realtime messages of a constant tau_ref
_AFTER_CHANGE = 1e-5  # [s] publish this long after a change: sgn(sin) is 0 at the crossing
_SOON = 1e-4  # [s]


class ReferenceNode(Node):
    """Publish ``mrfob_interfaces/TorqueReference`` at ``rate_hz`` from a live-tunable profile."""

    def __init__(self, **kwargs) -> None:
        super().__init__('reference', **kwargs)
        p = declare(self, REFERENCE)
        self.timing = p['timing']
        self._profile = self._candidate({})
        qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        self._publisher = self.create_publisher(TorqueReference, 'tau_ref', out_qos)
        self._t0 = None
        self._timer = None
        self._msg = TorqueReference()  # reused: one message object per node, not per tick
        if self.timing == 'lockstep':
            self._last = LastReply()
            self.create_subscription(Clock, '/clock', self._on_clock, qos)
        else:
            self._start_timer()
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        pr = self._profile
        self.get_logger().info(
            f'ready: {self.timing}, profile {pr.kind} (offset {pr.offset:g} N m, amplitude '
            f'{pr.amplitude:g} N m, frequency {pr.frequency:g} Hz)'
            + (f' at {p["rate_hz"]:g} Hz steps' if self.timing == 'lockstep' else ''))

    def _candidate(self, changes: dict) -> ReferenceProfile:
        """Profile from the current parameters overridden by ``changes`` (raises ValueError)."""
        values = {n: changes.get(n, self.get_parameter(n).value) for n in _PROFILE}
        return build(ReferenceProfile, REFERENCE, values)

    def _validate(self, parameters) -> SetParametersResult:
        why = reason(REFERENCE, parameters)
        if why:
            return rejected(f'invalid reference: {why}')
        try:
            self._candidate({p.name: p.value for p in parameters})
        except (TypeError, ValueError) as exc:
            names = ', '.join(p.name for p in parameters)
            return rejected(f'invalid reference: {names}: {exc}')
        return rejected(None)

    def _apply(self, parameters) -> None:
        self._profile = self._candidate({})
        if self.timing == 'realtime':
            self._reschedule(_SOON)  # publish the changed profile now

    def _start_timer(self) -> None:
        self._timer = self.create_timer(1.0 / self.get_parameter('rate_hz').value, self._tick)

    def _reschedule(self, delay: float) -> None:
        self._timer.timer_period_ns = max(int(delay * 1e9), 1000)
        self._timer.reset()

    def _tick(self) -> None:
        now = self.get_clock().now()
        if self._t0 is None:
            self._t0 = now
        t = (now - self._t0).nanoseconds * 1e-9
        self._msg.header.stamp = now.to_msg()
        self._msg.tau_ref = evaluate(self._profile, t)
        self._publisher.publish(self._msg)
        change = next_change(self._profile, t)
        if change is None:
            delay = 1.0 / self.get_parameter('rate_hz').value
        else:  # just after the next change, or the heartbeat
            delay = min(HEARTBEAT, change - t + _AFTER_CHANGE)
        self._reschedule(delay)

    def _on_clock(self, clock: Clock) -> None:
        step_clock = StepClock.from_rate(self.get_parameter('rate_hz').value)
        k = step_clock.step(clock.clock)
        if self._last.is_repeat(k):
            self._publisher.publish(self._last.reply)  # a re-sent step: the same sample
            return
        if k < self._last.step:
            return
        msg = TorqueReference()
        msg.header.stamp = clock.clock
        msg.tau_ref = evaluate(self._profile, k * step_clock.period)  # as the offline runner
        self._last.set(k, msg)
        self._publisher.publish(msg)


def main(args=None) -> None:
    """Run the reference node until Ctrl-C or shutdown."""
    run_node(ReferenceNode, args)


if __name__ == '__main__':
    main()
