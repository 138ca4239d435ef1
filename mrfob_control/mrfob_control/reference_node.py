"""Reference source node: publishes the torque reference tau_ref(t) on ``tau_ref``.

The profile (constant, step, the paper's square wave, sine, chirp, a table of points) comes
from parameters (:data:`mrfob_control.schemas.REFERENCE`) and can be changed while the node runs
with ``ros2 param set`` (the table's points are read-only: set at start-up); a change is
validated as a whole profile (:class:`mrfob_control.core.reference.ReferenceProfile`) and
rejected with its reason if invalid.
Timing (``timing``):

- ``realtime``: a timer at ``rate_hz``; t [s] is measured on the node's clock from the first
  tick, so a profile always starts at its t = 0.
- ``lockstep``: one sample per simulation step: every ``/clock`` message t_k (from the
  actuator node) is answered with tau_ref(t_k) stamped t_k, where t_k = k / ``rate_hz`` is
  computed exactly as the offline runner does (``rate_hz`` = the controller rate), so a
  lockstep run and an offline run see bit-identical references. A repeated clock message is
  answered with the same sample.
"""

from __future__ import annotations

import dataclasses

from mrfob_control.core.reference import evaluate, ReferenceProfile
from mrfob_control.ros.parameters import add_named_validator, declare, reason, rejected
from mrfob_control.ros.runner import run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import LastReply, state_qos, StepClock
from mrfob_control.schema import build
from mrfob_control.schemas import REFERENCE
from mrfob_interfaces.msg import TorqueReference
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

_PROFILE = tuple(p.name for p in REFERENCE.feeding())
_TABLE = ('table_t', 'table_tau_ref')  # read-only arrays the node adds to the profile


class ReferenceNode(Node):
    """Publish ``mrfob_interfaces/TorqueReference`` at ``rate_hz`` from a live-tunable profile."""

    def __init__(self, **kwargs) -> None:
        super().__init__('reference', **kwargs)
        p = declare(self, REFERENCE)
        self.timing = p['timing']
        self._profile = self._candidate({})
        qos = state_qos(self.timing)
        self._publisher = self.create_publisher(TorqueReference, 'tau_ref', qos)
        self._t0 = None
        self._timer = None
        if self.timing == 'lockstep':
            self._last = LastReply()
            self.create_subscription(Clock, '/clock', self._on_clock, qos)
        else:
            self._start_timer()
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)

    def _candidate(self, changes: dict) -> ReferenceProfile:
        """Profile from the current parameters overridden by ``changes`` (raises ValueError)."""
        values = {n: changes.get(n, self.get_parameter(n).value) for n in _PROFILE}
        # The table arrays feed no schema field: build the scalar part, then the whole profile
        # (validated as one, with the requested kind).
        scalar = build(ReferenceProfile, REFERENCE, {**values, 'profile': 'constant'})
        return dataclasses.replace(scalar, kind=values['profile'],
                                   **{n: self._array(n) for n in _TABLE})

    def _array(self, name: str) -> list[float]:
        try:
            return list(self.get_parameter(name).value or [])
        except ParameterUninitializedException:  # declared without a value: no table
            return []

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
        if any(p.name == 'rate_hz' for p in parameters) and self.timing == 'realtime':
            self._start_timer()

    def _start_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        period = 1.0 / self.get_parameter('rate_hz').value
        self._timer = self.create_timer(period, self._tick)

    def _tick(self) -> None:
        now = self.get_clock().now()
        if self._t0 is None:
            self._t0 = now
        t = (now - self._t0).nanoseconds * 1e-9
        msg = TorqueReference()
        msg.header.stamp = now.to_msg()
        msg.tau_ref = evaluate(self._profile, t)
        self._publisher.publish(msg)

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
