"""The arm's outer loop as a node: each joint's torque reference from the joint states.

    tau_ref = g_hat(q) + J_hat(q)^T W,   W = [F_d + hold;  hold]

(:class:`~mrfob_sim.core.arm.outer_loop.OuterLoop`: gravity compensation plus the push F_d(t)
into the surface at the end effector, and a pose hold in the directions the surface leaves
free, from the loop's own MuJoCo model instance). It needs MuJoCo, so it lives beside the
simulator: the controller it feeds (``mrfob_control``) runs without it on a robot computer.

- in: ``sensor_msgs/JointState`` on ``joint_states``: q and q' of the entries joint1 ...
  joint6 (matched by name, any order; the arm node publishes them with the motor entries);
- out: ``std_msgs/Float64MultiArray`` on ``controller/reference`` (the controller's
  ``~/reference``), tau_ref in joint order; in lockstep with the step index in a
  ``lockstep_step`` dimension, as the reference node;
- ``/diagnostics`` once a second.

The push follows :class:`~mrfob_sim.core.arm.force.PushProfile` (``push.*``: force steps then a
sine, repeated; live) on plant time, t = the state's stamp minus the first state's in real
time, t_k = k T in lockstep (the offline runner's instant, so a lockstep run computes the same
push). The hold gains (``hold.*``) are live; ``mass_scale`` gives the loop's model a mass
error.

Timing (``timing``): ``realtime``: one update per new joint state (newest wins; a state stamped
earlier than the newest is dropped), published at once, so the controller's next tick has the
reference of the newest state; an update is one jitted call of a few microseconds
(``benchmarks/bench_arm.py``). ``lockstep``: the state stamped t_k is answered with the
reference of step k, once (a re-sent state gets the same reply:
:class:`~mrfob_control.ros.lockstep.LockstepDriver`).
"""

from __future__ import annotations

import math

import numpy as np

from mrfob_control.interfaces import array_frame
from mrfob_control.ros.cdr import Reader
from mrfob_control.ros.diagnostics import Diagnostics, OK, RateMeter, Status, WARN
from mrfob_control.ros.lockstep import LockstepDriver
from mrfob_control.ros.parameters import add_named_validator, declare, reason, rejected
from mrfob_control.ros.runner import destroyed_on_failure, run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import publisher_qos, state_qos, StepClock
from mrfob_sim.arm_schemas import outer_loop_schema
from mrfob_sim.core.arm import ARM_JOINTS, ArmParams, PushProfile
from mrfob_sim.core.arm.outer_loop import HoldGains, OuterLoop
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

__all__ = ['OuterLoopNode', 'main']

_HOLD = ('K_t', 'D_t', 'K_r', 'D_r')
_PUSH = ('step_levels', 'step_duration', 'sine_offset', 'sine_amplitude', 'sine_frequency',
         'sine_duration')


class OuterLoopNode(Node):
    """Joint states in, the joints' torque references out (see the module docstring)."""

    @destroyed_on_failure
    def __init__(self, **kwargs) -> None:
        super().__init__('outer_loop', **kwargs)
        self.joints = list(ARM_JOINTS)
        self.schema = outer_loop_schema()
        p = declare(self, self.schema)
        self.timing = p['timing']
        lockstep = self.timing == 'lockstep'
        self.clock = StepClock.from_rate(p['rate_hz'])
        if len(p['contact_pose']) != len(self.joints) or \
                len(p['mass_scale']) != len(self.joints):
            msg = (f'contact_pose and mass_scale need one entry per joint ({len(self.joints)}), '
                   f'got {len(p["contact_pose"])} and {len(p["mass_scale"])}')
            raise ValueError(msg)
        self.push = self._push({})
        arm = ArmParams(contact_pose=tuple(p['contact_pose']), surface_tilt=p['surface_tilt'])
        scale = [float(s) for s in p['mass_scale']]
        self.loop = OuterLoop(arm, self._hold({}), None if all(s == 1.0 for s in scale)
                              else scale)
        self._states = Reader(JointState, ('header.stamp.sec', 'header.stamp.nanosec', 'name',
                                           'position', 'velocity'))
        self._names: tuple[str, ...] | None = None
        self._index: list[int] | None = None
        self._q = np.zeros(len(self.joints))
        self._q_dot = np.zeros(len(self.joints))
        self._t0_ns: int | None = None  # realtime: stamp of the first state [ns]
        self._newest_ns = -1
        self._fault = ''  # why the last state was not used ('' if it was)
        self._frame = array_frame(len(self.joints), lockstep)
        self._pub = self.create_publisher(Float64MultiArray, 'controller/reference',
                                          publisher_qos(self.timing))
        if lockstep:
            self._driver = LockstepDriver(('state',), self._step,
                                          lambda _name, _value, data: self._pub.publish(data))
        self.create_subscription(JointState, 'joint_states', self._on_state,
                                 state_qos(self.timing), raw=True)
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._rate = RateMeter()
        self.updates = 0
        Diagnostics(self, self._diagnostics)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        h = self.loop.hold
        self.get_logger().info(
            f'ready: {self.timing}, tau_ref = g(q) + J^T F_d for {", ".join(self.joints)}; '
            f'push steps {", ".join(f"{f:g}" for f in self.push.step_levels)} N of '
            f'{self.push.step_duration:g} s, then {self.push.sine_offset:g} - '
            f'{self.push.sine_amplitude:g} cos(2 pi {self.push.sine_frequency:g} Hz t) N for '
            f'{self.push.sine_duration:g} s; hold K_t {h.K_t:g} N/m, D_t {h.D_t:g} N s/m, '
            f'K_r {h.K_r:g} N m/rad, D_r {h.D_r:g} N m s/rad'
            + (f'; masses x {", ".join(f"{s:g}" for s in scale)}'
               if any(s != 1.0 for s in scale) else ''))

    # ---------------------------------------------------------------- parameters
    def _value(self, name: str, changes: dict):
        return changes[name] if name in changes else self.get_parameter(name).value

    def _push(self, changes: dict) -> PushProfile:
        v = {n: self._value(f'push.{n}', changes) for n in _PUSH}
        v['step_levels'] = tuple(v['step_levels'])
        return PushProfile(**v)

    def _hold(self, changes: dict) -> HoldGains:
        return HoldGains(**{n: self._value(f'hold.{n}', changes) for n in _HOLD})

    def _validate(self, parameters) -> SetParametersResult:
        why = reason(self.schema, parameters)
        if why:
            return rejected(why)
        changes = {p.name: p.value for p in parameters}
        try:
            self._push(changes)
            self._hold(changes)
        except (TypeError, ValueError) as exc:
            return rejected(f'{", ".join(sorted(changes))}: {exc}')
        return rejected(None)

    def _apply(self, parameters) -> None:
        names = {p.name for p in parameters}
        if any(n.startswith('push.') for n in names):
            self.push = self._push({})
        if any(n.startswith('hold.') for n in names):
            self.loop.set_hold(self._hold({}))

    # ---------------------------------------------------------------- states
    def _read(self, data: bytes) -> int | None:
        """Read q, q' of a JointState into the loop's inputs; return its stamp [ns] or None."""
        try:
            sec, nanosec, names, position, velocity = self._states(data)
        except ValueError:
            self._fault = 'a sample that is not a JointState'
            return None
        if names != self._names:
            where = {n: i for i, n in enumerate(names)}
            missing = [j for j in self.joints if j not in where]
            self._names = names
            self._index = None if missing else [where[j] for j in self.joints]
            if missing:
                self.get_logger().warn(f'joint_states has no entry {missing[0]!r}; no '
                                       'reference until it has every joint')
        index = self._index
        if index is None or max(index) >= min(len(position), len(velocity)):
            self._fault = 'joint_states without q or q_dot of every joint'
            return None
        q = [position[k] for k in index]
        q_dot = [velocity[k] for k in index]
        if not all(math.isfinite(x) for x in q + q_dot):
            self._fault = 'q or q_dot not finite'
            return None
        self._q[:] = q
        self._q_dot[:] = q_dot
        self._fault = ''
        return sec * 1_000_000_000 + nanosec

    def _update(self, t: float, step: int | None) -> bytes:
        """Compute tau_ref at push time t [s]; publish it; return the bytes."""
        self.loop.push(self.push.at(t))
        tau_ref = self.loop.update(self._q, self._q_dot)
        frame = self._frame
        frame['data'][:] = tau_ref
        if step is not None:
            frame['layout.dim.1.size'][...] = step
        data = frame.data()
        self._pub.publish(data)
        self.updates += 1
        self._rate.tick()
        return data

    def _on_state(self, data: bytes) -> None:
        if self.timing == 'lockstep':
            stamp = self._read(data)
            if stamp is None:
                return
            k = self.clock.index(stamp)
            if k > self._driver.next_step:  # the run started later than t = 0, or skipped
                self._driver.drop_until(k)
            self._driver.offer('state', k, True)
            return
        stamp = self._read(data)
        if stamp is None or stamp < self._newest_ns:  # a delayed state: dropped
            return
        self._newest_ns = stamp
        if self._t0_ns is None:
            self._t0_ns = stamp
        self._update((stamp - self._t0_ns) * 1e-9, None)

    def _step(self, k: int, inputs: dict) -> bytes:
        # As the offline runner: F_d(k T) with the state of step k (read by _on_state just
        # before the driver runs this step: one input per step, the step it completes).
        return self._update(k * self.clock.period, k)

    # ---------------------------------------------------------------- diagnostics
    def _diagnostics(self) -> list[Status]:
        rate, _, _ = self._rate.take()
        f_d = float(np.linalg.norm(self.loop.F_d))
        values = {'updates per second': rate, 'updates': self.updates, 'push F_d [N]': f_d,
                  **{f'tau_ref {j} [N m]': float(v) for j, v in zip(self.joints,
                                                                    self.loop.tau_ref,
                                                                    strict=True)}}
        if self._fault:
            return [Status(WARN, 'outer loop', self._fault, values)]
        if not self.updates:
            return [Status(WARN, 'outer loop', 'no joint states yet', values)]
        return [Status(OK, 'outer loop', 'running', values)]


def main(args=None) -> None:
    """Run the outer loop node."""
    run_node(OuterLoopNode, args)


if __name__ == '__main__':
    main()

