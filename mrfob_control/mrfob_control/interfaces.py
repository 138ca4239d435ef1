"""The controller's two interface profiles: the mrfob messages, and the ros2_control conventions.

- ``mrfob`` (one joint): ``mrfob_interfaces/ActuatorState`` on ``actuator_state`` in,
  ``TorqueReference`` on ``tau_ref``, ``TorqueCommand`` on ``tau_m_cmd`` out; the actuator
  reports the torque it applied, and whether it clamped, timed out or lost its environment.
- ``joint_state`` (N joints): ``sensor_msgs/JointState`` on ``joint_states`` (what
  joint_state_broadcaster publishes; remap it), matched by name in any order, extra joints
  ignored: theta, theta' from a joint's position and velocity, tau_e from its effort (or from
  other entries, ``theta_source``/``tau_e_source``, for a driver that reports the motor side
  and the spring torque under other names); the reference as ``std_msgs/Float64MultiArray`` on
  ``~/reference`` and the effort commands as Float64MultiArray on ``commands_topic``, both in
  ``joints`` order, reliable: what a ``ForwardCommandController`` with ``interface_name:
  effort`` consumes.

Each profile fills the tick's input rows of :class:`~mrfob_control.core.joints.JointControllers`
(``fill``), marks the joints whose input is missing or broken (they get 0 N m that tick, named
in :attr:`faults`), and publishes the commands. Float64MultiArray has no header: in lockstep the
step index t_k = k T travels in a ``layout.dim`` entry labelled ``lockstep_step`` (size = k), which
a ForwardCommandController ignores (it reads ``data`` only).
"""

from __future__ import annotations

import math

from mrfob_control.core.compensation import (
    I_APPLIED,
    I_TAU_E,
    I_THETA,
    I_THETA_DOT,
    I_USE_APPLIED,
    I_VALID,
)
from mrfob_control.ros.timing import ns_from_stamp, set_stamp, with_liveliness
from mrfob_control.ros.wire import create_fast_publisher, destroy_publisher
from mrfob_interfaces.msg import ActuatorState, TorqueCommand, TorqueReference
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

__all__ = ['LOCKSTEP_STEP', 'JointStateIO', 'MrfobIO', 'array_step', 'make_io', 'set_array']

LOCKSTEP_STEP = 'lockstep_step'
# ForwardCommandController subscribes with the system default QoS: reliable, keep last 10.
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)


def set_array(msg: Float64MultiArray, values, step: int | None = None) -> Float64MultiArray:
    """Fill ``msg`` with ``values`` (one per joint) and, in lockstep, the step index k."""
    msg.data = [float(v) for v in values]
    dims = [MultiArrayDimension(label='joints', size=len(msg.data), stride=len(msg.data))]
    if step is not None:
        dims.append(MultiArrayDimension(label=LOCKSTEP_STEP, size=int(step), stride=0))
    msg.layout.dim = dims
    return msg


def array_step(msg: Float64MultiArray) -> int | None:
    """Return the lockstep step index a Float64MultiArray carries, or None."""
    return next((int(d.size) for d in msg.layout.dim if d.label == LOCKSTEP_STEP), None)


class MrfobIO:
    """One joint through the mrfob messages (see the module docstring)."""

    state_type = ActuatorState
    state_topic = 'actuator_state'
    state_depth = 8  # realtime states queued for received() (4 ms at 2 kHz) [1]
    reference_type = TorqueReference
    reference_topic = 'tau_ref'

    def __init__(self, node, joints, out_qos, settings) -> None:
        if len(joints) != 1:
            msg = (f'interface mrfob drives one joint, got joints = {list(joints)}; use '
                   'interface joint_state for several')
            raise ValueError(msg)
        self.n = 1
        self.faults = ['']
        self._clock = settings['clock']
        self._pub = create_fast_publisher(
            node, TorqueCommand, 'tau_m_cmd',
            with_liveliness(out_qos, settings['liveliness_lease']))
        self._cmd = TorqueCommand()
        # Realtime: the torque impulse applied since the state last used [N m ns], from the
        # tau_m of every state received (see received()), and the stamps it runs between [ns].
        self._impulse = 0.0
        self._from_ns: int | None = None  # stamp of the state the last fresh tick used
        self._seen_ns: int | None = None  # stamp of the newest state received

    @staticmethod
    def stamp(msg):
        """Return the header stamp of a state message."""
        return msg.header.stamp

    @staticmethod
    def environment_lost(msg) -> bool:
        """Return whether the actuator reports a lost environment."""
        return msg.environment_lost

    def received(self, msg: ActuatorState, s: int) -> None:
        """Add a newer state's impulse, tau_m over [previous state's stamp, s] (realtime; s [ns]).

        Each state's tau_m is the mean applied over the interval since the actuator's previous
        state, so the sum over the states received is the impulse since the state last used,
        also when the controller skipped states (two arrived between its ticks). Only the
        used state's tau_m put a reference step's 23.9 N m over 0.9 ms of which 0.8 ms had run
        at 0.4 N m: tau_frc_hat -2.68 N m in one tick (bench_realtime run, Dec 24).
        """
        if self._seen_ns is None or s < self._seen_ns:
            # The first state, or the states start over (an older stamp passes the controller
            # only after a reset: reactivated, a restarted driver's clock): a new chain.
            self._seen_ns, self._impulse, self._from_ns = s, 0.0, None
        elif s > self._seen_ns:
            self._impulse += msg.tau_m * (s - self._seen_ns)
            self._seen_ns = s

    def fill(self, msg: ActuatorState, inputs, fresh: bool) -> None:
        """Write the joint's theta, theta', tau_e, validity and applied torque into ``inputs``."""
        row = inputs[0]
        row[I_THETA], row[I_THETA_DOT], row[I_TAU_E] = msg.theta, msg.theta_dot, msg.tau_e
        ok = math.isfinite(msg.tau_e) and math.isfinite(msg.theta)
        row[I_VALID] = 1.0 if ok else 0.0
        self.faults[0] = '' if ok else 'theta or tau_e not finite'
        # A new state (realtime) carries the torque applied over the actuator's last period
        # before its stamp: that, not the last command, entered the plant over the interval
        # the observer integrates up to this sample (a clamp, a command timeout, a lost
        # environment, or a command that arrived after the sample was taken: a reference
        # step then read 7.8 N m of friction, Dec 15), averaged over the states since the one
        # last used (received()). Lockstep: the command (exact loop).
        applied = msg.tau_m
        if fresh:
            s = ns_from_stamp(msg.header.stamp)
            if self._from_ns is not None and s == self._seen_ns and s > self._from_ns:
                mean = self._impulse / (s - self._from_ns)
                applied = mean if math.isfinite(mean) else applied
            self._impulse, self._from_ns = 0.0, self._seen_ns
        row[I_APPLIED] = applied
        row[I_USE_APPLIED] = 1.0 if fresh else 0.0

    def reference(self, msg: TorqueReference):
        """Return (lockstep step index of its stamp, values) of a reference message."""
        return self._clock.step(msg.header.stamp), (msg.tau_ref,)

    def publish(self, taus, stamp_ns: int, state, step: int | None,
                reuse: bool) -> TorqueCommand:
        """Publish the command; return it (a new one unless ``reuse``)."""
        cmd = self._cmd if reuse else TorqueCommand()
        set_stamp(cmd.header.stamp, stamp_ns)
        cmd.tau_m = float(taus[0])
        if state is None:
            cmd.state_stamp.sec = cmd.state_stamp.nanosec = 0
        else:  # lets the actuator time the loop
            cmd.state_stamp.sec = state.header.stamp.sec
            cmd.state_stamp.nanosec = state.header.stamp.nanosec
        self._pub.publish(cmd)
        return cmd

    def republish(self, cmd) -> None:
        """Send a command again (lockstep: the actuator re-sent its state)."""
        self._pub.publish(cmd)

    def destroy(self, node) -> None:
        """Destroy the command publisher."""
        destroy_publisher(node, self._pub)


class JointStateIO:
    """N joints through JointState in and Float64MultiArray out (see the module docstring)."""

    state_type = JointState
    state_topic = 'joint_states'
    state_depth = 1  # the newest only: nothing is added up (received())
    reference_type = Float64MultiArray
    reference_topic = '~/reference'

    def __init__(self, node, joints, out_qos, settings) -> None:
        self.n = len(joints)
        self.joints = list(joints)
        self.faults = [''] * self.n
        self._theta_src = [settings[j]['theta_source'] or j for j in joints]
        self._tau_e_src = [settings[j]['tau_e_source'] or j for j in joints]
        self._names: tuple[str, ...] | None = None
        self._pos: list[int | None] = []
        self._eff: list[int | None] = []
        self._pub = node.create_publisher(
            Float64MultiArray, settings['commands_topic'],
            with_liveliness(COMMAND_QOS, settings['liveliness_lease']))
        self._cmd = Float64MultiArray()
        self._newest_ns = -1

    @staticmethod
    def stamp(msg):
        """Return the header stamp of a state message."""
        return msg.header.stamp

    @staticmethod
    def environment_lost(msg) -> bool:
        """Return False: a robot's JointState says nothing of an environment."""
        return False

    @staticmethod
    def received(msg: JointState, s: int) -> None:
        """Nothing to add up: a robot's effort is measured, not the torque it applied."""

    def _index(self, names) -> None:
        if tuple(names) == self._names:
            return
        self._names = tuple(names)
        where = {n: i for i, n in enumerate(names)}
        self._pos = [where.get(s) for s in self._theta_src]
        self._eff = [where.get(s) for s in self._tau_e_src]

    def fill(self, msg: JointState, inputs, fresh: bool) -> None:
        """Write each joint's theta, theta', tau_e and validity into ``inputs``."""
        self._index(msg.name)
        stamp = ns_from_stamp(msg.header.stamp)
        backwards = stamp < self._newest_ns
        self._newest_ns = max(self._newest_ns, stamp)
        n_pos, n_vel, n_eff = len(msg.position), len(msg.velocity), len(msg.effort)
        for i in range(self.n):
            row = inputs[i]
            p, e = self._pos[i], self._eff[i]
            fault = ''
            if backwards:
                fault = 'stamp went backwards'
            elif p is None or e is None:
                missing = self._theta_src[i] if p is None else self._tau_e_src[i]
                fault = f'no entry {missing!r} in the JointState'
            elif p >= n_pos or e >= n_eff or (n_vel and p >= n_vel):
                fault = (f'JointState arrays too short ({n_pos} positions, {n_vel} velocities,'
                         f' {n_eff} efforts for {len(msg.name)} names)')
            else:
                row[I_THETA] = msg.position[p]
                row[I_THETA_DOT] = msg.velocity[p] if n_vel else math.nan
                row[I_TAU_E] = msg.effort[e]
                if not (math.isfinite(row[I_THETA]) and math.isfinite(row[I_TAU_E])):
                    fault = 'position or effort not finite'
            if fault:  # not used this tick; shown as unknown in controller_state
                row[I_THETA] = row[I_THETA_DOT] = row[I_TAU_E] = math.nan
            self.faults[i] = fault
            row[I_VALID] = 0.0 if fault else 1.0
            row[I_USE_APPLIED] = 0.0  # a robot's effort is measured, not the applied command

    @staticmethod
    def reference(msg: Float64MultiArray):
        """Return (lockstep step index or None, values) of a reference message."""
        return array_step(msg), tuple(msg.data)

    def publish(self, taus, stamp_ns: int, state, step: int | None,
                reuse: bool) -> Float64MultiArray:
        """Publish the effort commands in joints order; return the message."""
        cmd = set_array(self._cmd if reuse else Float64MultiArray(), taus, step)
        self._pub.publish(cmd)
        return cmd

    def republish(self, cmd) -> None:
        """Send a command again (lockstep: the actuator re-sent its state)."""
        self._pub.publish(cmd)

    def destroy(self, node) -> None:
        """Destroy the command publisher."""
        node.destroy_publisher(self._pub)


def make_io(interface: str, node, joints, out_qos, settings):
    """Return the interface profile object of ``interface`` ('mrfob' or 'joint_state')."""
    cls = {'mrfob': MrfobIO, 'joint_state': JointStateIO}[interface]
    return cls(node, joints, out_qos, settings)
