"""Reference source node: publishes the torque reference tau_ref(t) on ``tau_ref``.

The profile (constant, step, the paper's square wave, sine, chirp) comes from parameters and can
be changed while the node runs with ``ros2 param set``; a change is validated as a whole profile
(:class:`mrfob_control.core.reference.ReferenceProfile`) and rejected with its reason if invalid.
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

from dataclasses import fields, replace

from mrfob_control.core.reference import evaluate, KINDS, ReferenceProfile
from mrfob_interfaces.msg import TorqueReference
from rcl_interfaces.msg import (
    FloatingPointRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from mrfob_sim.node_utils import (
    add_named_validator,
    declare_scheduling,
    declare_choice,
    MODES,
    ns_from_stamp,
    run_node,
    state_qos,
)
from rosgraph_msgs.msg import Clock

# name -> (description with unit, lower bound, upper bound); bounds are enforced by rclpy.
_FLOAT_PARAMETERS = {
    'offset': ('constant part of tau_ref [N m]', -1e3, 1e3),
    'amplitude': ('amplitude of the varying part of tau_ref [N m]', -1e3, 1e3),
    'frequency': ('square/sine frequency, chirp start frequency f0 [Hz]', 0.0, 1e4),
    'frequency_end': ('chirp frequency f1 reached at t_end [Hz]', 0.0, 1e4),
    't_end': ('chirp: time at which frequency_end is reached [s]', 0.0, 1e6),
    't_step': ('step: time of the step [s]', 0.0, 1e6),
}


def _float_descriptor(description: str, lower: float, upper: float) -> ParameterDescriptor:
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE,
        description=description,
        floating_point_range=[FloatingPointRange(from_value=lower, to_value=upper, step=0.0)],
    )


class ReferenceNode(Node):
    """Publish ``mrfob_interfaces/TorqueReference`` at ``rate_hz`` from a live-tunable profile."""

    def __init__(self, **kwargs) -> None:
        super().__init__('reference', **kwargs)
        self.timing = declare_choice(self, 'timing', 'realtime', MODES,
                                     'realtime: own timer; lockstep: one sample per /clock step',
                                     read_only=True)
        self.declare_parameter(
            'profile', 'constant',
            ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING,
                description='reference profile kind',
                additional_constraints='one of: ' + ', '.join(KINDS)))
        for name, (description, lower, upper) in _FLOAT_PARAMETERS.items():
            self.declare_parameter(name, 0.0, _float_descriptor(description, lower, upper))
        self.declare_parameter(
            'rate_hz', 100.0,
            _float_descriptor('publication rate of tau_ref [Hz]; lockstep: the controller '
                              'rate', 1.0, 1e5))

        self._profile = self._candidate({})
        qos = state_qos(self.timing)
        self._publisher = self.create_publisher(TorqueReference, 'tau_ref', qos)
        self._t0 = None
        self._timer = None
        if self.timing == 'lockstep':
            self._last_k = -1
            self._last_msg = None
            self.create_subscription(Clock, '/clock', self._on_clock, qos)
        else:
            self._start_timer()
        declare_scheduling(self)  # before the validator: not a parameter it checks
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)

    def _candidate(self, changes: dict) -> ReferenceProfile:
        """Profile from the current parameters overridden by ``changes`` (raises ValueError)."""
        values = {f.name: self.get_parameter(f.name if f.name != 'kind' else 'profile').value
                  for f in fields(ReferenceProfile)}
        profile = ReferenceProfile(**values)
        if changes:
            profile = replace(profile, **changes)
        return profile

    def _validate(self, parameters) -> SetParametersResult:
        changes = {('kind' if p.name == 'profile' else p.name): p.value
                   for p in parameters if p.name != 'rate_hz'}
        try:
            self._candidate(changes)
        except (TypeError, ValueError) as exc:
            names = ', '.join(p.name for p in parameters)  # issue 7: name the parameter
            return SetParametersResult(successful=False,
                                       reason=f'invalid reference: {names}: {exc}')
        return SetParametersResult(successful=True)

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
        period = 1.0 / self.get_parameter('rate_hz').value
        k = round(ns_from_stamp(clock.clock) / round(period * 1e9))
        if k == self._last_k:
            self._publisher.publish(self._last_msg)  # a re-sent step: the same sample
            return
        if k < self._last_k:
            return
        msg = TorqueReference()
        msg.header.stamp = clock.clock
        msg.tau_ref = evaluate(self._profile, k * period)  # as the offline runner: k T
        self._last_k, self._last_msg = k, msg
        self._publisher.publish(msg)


def main(args=None) -> None:
    """Run the reference node until Ctrl-C or shutdown."""
    run_node(ReferenceNode, args)


if __name__ == '__main__':
    main()
