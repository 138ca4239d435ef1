"""Reference source node: the torque reference tau_ref(t) of every joint.

One profile per joint (constant, step, the paper's square wave, sine, chirp, a table of
points) from parameters (:func:`mrfob_control.schemas.reference_schema`: plain names for one
joint, ``<joint>.<name>`` for several); a profile can be changed while the node runs with
``ros2 param set`` (a table's points are read-only: set at start-up), validated as a whole
(:class:`mrfob_control.core.reference.ReferenceProfile`) and rejected with its reason if
invalid. Published (``interface``) as ``mrfob_interfaces/TorqueReference`` on
``tau_ref`` (one joint) or as ``std_msgs/Float64MultiArray`` on ``controller/reference`` (the
controller's ``~/reference`` in the joint_state profile), one value per joint.

Timing (``timing``):

- ``realtime``: t [s] is measured on the node's clock from the first tick, so a profile
  always starts at its t = 0. Continuous profiles (sine, chirp) are published at ``rate_hz``;
  when every joint's profile is piecewise constant (constant, step, square) the reference goes
  out just after each change and every ``HEARTBEAT`` otherwise (the controller holds the last
  value): the paper's 0.2 Hz square wave needs 2 messages a second, not 2000.
- ``lockstep``: one sample per simulation step: every ``/clock`` message t_k (from the
  actuator node) is answered with tau_ref(t_k) of step k, where t_k = k / ``rate_hz`` is
  computed exactly as the offline runner does (``rate_hz`` = the controller rate), so a
  lockstep run and an offline run see bit-identical references. A repeated clock message is
  answered with the same sample.
"""

from __future__ import annotations

import dataclasses
import math

from mrfob_control.core.reference import evaluate, next_change, ReferenceProfile
from mrfob_control.interfaces import set_array
from mrfob_control.ros.lockstep import LockstepDriver
from mrfob_control.ros.parameters import add_named_validator, declare, descriptor, reason, \
    rejected
from mrfob_control.ros.realtime import every
from mrfob_control.ros.runner import destroyed_on_failure, run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import ns_from_stamp, publisher_qos, set_stamp, state_qos, \
    StepClock
from mrfob_control.ros.wire import create_fast_publisher, create_fast_subscription
from mrfob_control.schema import build, check_joint_names, joint_parameter, Schema
from mrfob_control.schemas import REFERENCE_JOINT, reference_schema
from mrfob_interfaces.msg import TorqueReference
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

_JOINT = Schema('joint', REFERENCE_JOINT)
_PROFILE = tuple(p.name for p in _JOINT.feeding())
_TABLE = ('table_t', 'table_tau_ref')  # read-only arrays the node adds to the profile
HEARTBEAT = 0.05  # [s] longest gap between two realtime messages of a constant tau_ref
_AFTER_CHANGE = 1e-5  # [s] publish this long after a change: sgn(sin) is 0 at the crossing
_SOON = 1e-4  # [s]


class ReferenceNode(Node):
    """Publish the reference of every joint from live-tunable profiles."""

    @destroyed_on_failure
    def __init__(self, **kwargs) -> None:
        super().__init__('reference', **kwargs)
        base = reference_schema(['joint1'])
        joints = self.declare_parameter('joints', base['joints'].default,
                                        descriptor(base['joints'])).value
        self.joints = check_joint_names(joints, reserved=base.names)
        self.schema = reference_schema(self.joints)
        p = declare(self, self.schema)
        self.timing = p['timing']
        self.interface = p['interface']
        if self.interface == 'mrfob' and len(self.joints) != 1:
            msg = (f'interface mrfob publishes one joint, got joints = {self.joints}; use '
                   'interface joint_state for several')
            raise ValueError(msg)
        self._profiles = [self._candidate(j, {}) for j in self.joints]
        qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        if self.interface == 'mrfob':
            self._publisher = create_fast_publisher(self, TorqueReference, 'tau_ref', out_qos)
        else:
            self._publisher = self.create_publisher(Float64MultiArray, 'controller/reference',
                                                    out_qos)
        self._t0 = None
        self._task = None
        self._due_ns = None  # [ns] when the realtime tick after the next is due
        self._msg = self._new_msg()  # reused: one message object, not one per tick
        if self.timing == 'lockstep':
            # One input per step, /clock t_k; a repeated one is answered with the same sample.
            self._driver = LockstepDriver(('clock',), self._step,
                                          lambda _name, _value, msg: self._publisher.publish(msg))
            self._step_clock = StepClock.from_rate(p['rate_hz'])  # renewed when it is set
            create_fast_subscription(self, Clock, '/clock', self._on_clock, qos)
        else:
            self._task = every(self, 1.0 / p['rate_hz'], self._tick, shared=False)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        parts = [f'{j + ": " if len(self.joints) > 1 else ""}profile {pr.kind} (offset '
                 f'{pr.offset:g} N m, amplitude {pr.amplitude:g} N m, frequency '
                 f'{pr.frequency:g} Hz)' for j, pr in zip(self.joints, self._profiles,
                                                          strict=True)]
        self.get_logger().info(
            f'ready: {self.timing}, interface {self.interface}, ' + '; '.join(parts)
            + (f' at {p["rate_hz"]:g} Hz steps' if self.timing == 'lockstep' else ''))

    @property
    def _profile(self) -> ReferenceProfile:
        """The first joint's profile (the single-joint node's)."""
        return self._profiles[0]

    def _candidate(self, joint: str, changes: dict) -> ReferenceProfile:
        """Profile of ``joint`` from its parameters overridden by ``changes`` (ValueError)."""
        values = {}
        for n in _PROFILE:
            full = joint_parameter(self.joints, joint, n)
            values[n] = changes[full] if full in changes else self.get_parameter(full).value
        # The table arrays feed no schema field: build the scalar part, then the whole profile
        # (validated as one, with the requested kind).
        scalar = build(ReferenceProfile, _JOINT, {**values, 'profile': 'constant'})
        return dataclasses.replace(
            scalar, kind=values['profile'],
            **{n: self._array(joint_parameter(self.joints, joint, n)) for n in _TABLE})

    def _array(self, name: str) -> list[float]:
        try:
            return list(self.get_parameter(name).value or [])
        except ParameterUninitializedException:  # declared without a value: no table
            return []

    def _validate(self, parameters) -> SetParametersResult:
        why = reason(self.schema, parameters)
        if why:
            return rejected(f'invalid reference: {why}')
        changes = {p.name: p.value for p in parameters}
        try:
            for joint in self.joints:
                self._candidate(joint, changes)
        except (TypeError, ValueError) as exc:
            names = ', '.join(p.name for p in parameters)
            return rejected(f'invalid reference: {names}: {exc}')
        return rejected(None)

    def _apply(self, parameters) -> None:
        self._profiles = [self._candidate(j, {}) for j in self.joints]
        if self.timing == 'lockstep':
            self._step_clock = StepClock.from_rate(self.get_parameter('rate_hz').value)
        if self.timing == 'realtime':  # publish the changed profile now
            now_ns = self.get_clock().now().nanoseconds
            self._reschedule(now_ns + int(_SOON * 1e9), now_ns)

    def _new_msg(self):
        return TorqueReference() if self.interface == 'mrfob' else Float64MultiArray()

    def _fill(self, msg, stamp_ns: int, t: float, step: int | None):
        values = [evaluate(pr, t) for pr in self._profiles]
        if self.interface == 'mrfob':
            set_stamp(msg.header.stamp, stamp_ns)
            msg.tau_ref = values[0]
        else:
            set_array(msg, values, step)
        return msg

    def destroy_node(self) -> None:
        """Stop ticking, then destroy the node."""
        if self._task is not None:
            self._task.cancel()
            self._task = None
        super().destroy_node()

    # ---------------------------------------------------------------- realtime
    def _reschedule(self, due_ns: int, now_ns: int) -> None:
        self._due_ns = due_ns
        self._task.delay(due_ns - now_ns)

    def _tick(self) -> None:
        now = self.get_clock().now()
        now_ns = now.nanoseconds
        if self._t0 is None:
            self._t0 = now
        t = (now - self._t0).nanoseconds * 1e-9
        msg = self._fill(self._msg, now_ns, t, None)
        self._publisher.publish(msg)
        changes = [next_change(pr, t) for pr in self._profiles]
        # The fixed rate and the heartbeat count from when this tick was due, not from when
        # it ran: a timer reset from each callback adds every callback's lateness to the
        # period (a 20 Hz heartbeat came out at 18.75 Hz on a loaded machine). More than a
        # period late, the next one counts from now (no burst of catch-up messages).
        continuous = any(c is None for c in changes)  # a profile that changes all the time
        period_ns = int((1.0 / self.get_parameter('rate_hz').value if continuous
                         else HEARTBEAT) * 1e9)
        due_ns = (self._due_ns if self._due_ns is not None else now_ns) + period_ns
        if due_ns <= now_ns:
            due_ns = now_ns + period_ns
        if not continuous and math.isfinite(min(changes)):
            # just after the next change, if sooner (a constant profile has none: inf)
            change_ns = self._t0.nanoseconds + int((min(changes) + _AFTER_CHANGE) * 1e9)
            due_ns = min(due_ns, max(change_ns, now_ns))
        self._reschedule(due_ns, now_ns)

    # ---------------------------------------------------------------- lockstep
    def _on_clock(self, clock: Clock) -> None:
        k = self._step_clock.step(clock.clock)
        if k > self._driver.next_step:  # the run started later than t = 0, or skipped ahead
            self._driver.drop_until(k)
        self._driver.offer('clock', k, clock.clock)

    def _step(self, k: int, inputs: dict):
        # As the offline runner: tau_ref(k T). The message is reused: only the last step's
        # reply is ever re-sent, and publish() serializes at once.
        msg = self._fill(self._msg, ns_from_stamp(inputs['clock']), k * self._step_clock.period,
                         k)
        self._publisher.publish(msg)
        return msg


def main(args=None) -> None:
    """Run the reference node until Ctrl-C or shutdown."""
    run_node(ReferenceNode, args)


if __name__ == '__main__':
    main()
