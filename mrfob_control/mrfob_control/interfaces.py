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

Each profile reads its state messages off the wire (no rosidl object per message:
:mod:`mrfob_control.ros.wire`, :mod:`mrfob_control.ros.cdr`), fills the tick's input rows of
:class:`~mrfob_control.core.joints.JointControllers` (``fill``), marks the joints whose input
is missing or broken (they get 0 N m that tick, named in :attr:`faults`), and publishes the
commands as bytes. Float64MultiArray has no header: in lockstep the step index t_k = k T
travels in a ``layout.dim`` entry labelled ``lockstep_step`` (size = k), which a
ForwardCommandController ignores (it reads ``data`` only).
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
from mrfob_control.ros.cdr import Frame, Reader
from mrfob_control.ros.wire import codec_for, create_fast_publisher, destroy_publisher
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
_COMMAND = codec_for(TorqueCommand).stamped_packer()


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


def array_frame(n: int, lockstep: bool) -> Frame:
    """Return a Float64MultiArray frame of ``n`` values (and a lockstep_step entry)."""
    dims = [{'label': 'joints', 'size': n, 'stride': n}]
    if lockstep:
        dims.append({'label': LOCKSTEP_STEP, 'size': 0, 'stride': 0})
    return Frame(Float64MultiArray, {'layout.dim': dims, 'data': n})


class MrfobIO:
    """One joint through the mrfob messages (see the module docstring)."""

    state_type = ActuatorState
    state_topic = 'actuator_state'
    state_depth = 8  # realtime states queued for received() (4 ms at 2 kHz) [1]
    reference_type = TorqueReference
    reference_topic = 'tau_ref'
    raw = False  # the subscriptions hand over views of the flat messages (wire.py)

    def __init__(self, node, joints, out_qos, settings) -> None:
        if len(joints) != 1:
            msg = (f'interface mrfob drives one joint, got joints = {list(joints)}; use '
                   'interface joint_state for several')
            raise ValueError(msg)
        self.n = 1
        self.faults = ['']
        self._clock = settings['clock']
        self._pub = create_fast_publisher(node, TorqueCommand, 'tau_m_cmd', out_qos)
        # Realtime: the torque impulse applied since the state last used [N m ns], from the
        # tau_m of every state received (see received()), and the stamps it runs between [ns].
        self._impulse = 0.0
        self._from_ns: int | None = None  # stamp of the state the last fresh tick used
        self._seen_ns: int | None = None  # stamp of the newest state received

    @staticmethod
    def read(msg):
        """Return the state of a message (the view the subscription gave)."""
        return msg

    @staticmethod
    def stamp_ns(state) -> int:
        """Return the header stamp of a state [ns]."""
        stamp = state.header.stamp
        return stamp.sec * 1_000_000_000 + stamp.nanosec

    @staticmethod
    def environment_lost(state) -> bool:
        """Return whether the actuator reports a lost environment."""
        return state.environment_lost

    def received(self, state, s: int) -> None:
        """Add a newer state's impulse, tau_m over [previous state's stamp, s] (realtime; s [ns]).

        Each state's tau_m is the mean applied over the interval since the actuator's previous
        state, so the sum over the states received is the impulse since the state last used,
        also when the controller skipped states (two arrived between its ticks). Only the
        used state's tau_m put a reference step's 23.9 N m over 0.9 ms of which 0.8 ms had run
        at 0.4 N m: tau_frc_hat -2.68 N m in one tick (a bench_realtime run;
        tests/integration/test_node_safety.py shows it).
        """
        if self._seen_ns is None or s < self._seen_ns:
            # The first state, or the states start over (an older stamp passes the controller
            # only after a reset: reactivated, a restarted driver's clock): a new chain.
            self._seen_ns, self._impulse, self._from_ns = s, 0.0, None
        elif s > self._seen_ns:
            self._impulse += state.tau_m * (s - self._seen_ns)
            self._seen_ns = s

    def fill(self, state, inputs, fresh: bool) -> None:
        """Write the joint's theta, theta', tau_e, validity and applied torque into ``inputs``."""
        row = inputs[0]
        row[I_THETA], row[I_THETA_DOT], row[I_TAU_E] = state.theta, state.theta_dot, state.tau_e
        ok = math.isfinite(state.tau_e) and math.isfinite(state.theta)
        row[I_VALID] = 1.0 if ok else 0.0
        self.faults[0] = '' if ok else 'theta or tau_e not finite'
        # A new state (realtime) carries the torque applied over the actuator's last period
        # before its stamp: that, not the last command, entered the plant over the interval
        # the observer integrates up to this sample (a clamp, a command timeout, a lost
        # environment, or a command that arrived after the sample was taken: a reference
        # step then read 7.8 N m of friction), averaged over the states since the one last
        # used (received()). Lockstep: the command (exact loop).
        applied = state.tau_m
        if fresh:
            s = self.stamp_ns(state)
            if self._from_ns is not None and s == self._seen_ns and s > self._from_ns:
                mean = self._impulse / (s - self._from_ns)
                applied = mean if math.isfinite(mean) else applied
            self._impulse, self._from_ns = 0.0, self._seen_ns
        row[I_APPLIED] = applied
        row[I_USE_APPLIED] = 1.0 if fresh else 0.0

    def reference(self, msg):
        """Return (lockstep step index of its stamp, values) of a reference message."""
        return self._clock.step(msg.header.stamp), (msg.tau_ref,)

    def publish(self, taus, stamp_ns: int, state, step: int | None) -> bytes:
        """Publish the command; return its bytes (a re-send sends them again)."""
        if state is None:
            source = (0, 0)
        else:  # lets the actuator time the loop
            source = (state.header.stamp.sec, state.header.stamp.nanosec)
        data = _COMMAND(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000, float(taus[0]),
                        *source)
        self._pub.publisher.publish(data)
        return data

    def republish(self, data: bytes) -> None:
        """Send a command again (lockstep: the actuator re-sent its state)."""
        self._pub.publisher.publish(data)

    def destroy(self, node) -> None:
        """Destroy the command publisher."""
        destroy_publisher(node, self._pub)


class _JointStateSample:
    """What the controller reads of a JointState: its stamp and the arrays."""

    __slots__ = ('stamp_ns', 'name', 'position', 'velocity', 'effort')

    def __init__(self, stamp_ns, name, position, velocity, effort) -> None:
        self.stamp_ns, self.name = stamp_ns, name
        self.position, self.velocity, self.effort = position, velocity, effort


class JointStateIO:
    """N joints through JointState in and Float64MultiArray out (see the module docstring)."""

    state_type = JointState
    state_topic = 'joint_states'
    state_depth = 1  # the newest only: nothing is added up (received())
    reference_type = Float64MultiArray
    reference_topic = '~/reference'
    raw = True  # the subscriptions hand over the CDR bytes (read off the wire here)

    def __init__(self, node, joints, out_qos, settings) -> None:
        self.n = len(joints)
        self.joints = list(joints)
        self.faults = [''] * self.n
        self._theta_src = [settings[j]['theta_source'] or j for j in joints]
        self._tau_e_src = [settings[j]['tau_e_source'] or j for j in joints]
        self._names: tuple[str, ...] | None = None
        self._pos: list[int | None] = []
        self._eff: list[int | None] = []
        self._pub = node.create_publisher(Float64MultiArray, settings['commands_topic'],
                                          COMMAND_QOS)
        self._lockstep = settings['lockstep']
        self._cmd = array_frame(self.n, self._lockstep)
        self._newest_ns = -1
        self._states = Reader(JointState, ('header.stamp.sec', 'header.stamp.nanosec', 'name',
                                           'position', 'velocity', 'effort'))
        self._refs = Reader(Float64MultiArray, ('layout.dim', 'data'))

    def read(self, data: bytes) -> _JointStateSample | None:
        """Return the state in ``data`` (None: not a JointState, dropped)."""
        try:
            sec, nanosec, name, position, velocity, effort = self._states(data)
        except ValueError:
            return None
        return _JointStateSample(sec * 1_000_000_000 + nanosec, name, position, velocity,
                                 effort)

    @staticmethod
    def stamp_ns(state) -> int:
        """Return the header stamp of a state [ns]."""
        return state.stamp_ns

    @staticmethod
    def environment_lost(state) -> bool:
        """Return False: a robot's JointState says nothing of an environment."""
        return False

    @staticmethod
    def received(state, s: int) -> None:
        """Nothing to add up: a robot's effort is measured, not the torque it applied."""

    def _index(self, names) -> None:
        if names == self._names:
            return
        self._names = names
        where = {n: i for i, n in enumerate(names)}
        self._pos = [where.get(s) for s in self._theta_src]
        self._eff = [where.get(s) for s in self._tau_e_src]

    def fill(self, state, inputs, fresh: bool) -> None:
        """Write each joint's theta, theta', tau_e and validity into ``inputs``."""
        self._index(state.name)
        backwards = state.stamp_ns < self._newest_ns
        self._newest_ns = max(self._newest_ns, state.stamp_ns)
        position, velocity, effort = state.position, state.velocity, state.effort
        n_pos, n_vel, n_eff = len(position), len(velocity), len(effort)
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
                         f' {n_eff} efforts for {len(state.name)} names)')
            else:
                row[I_THETA] = position[p]
                row[I_THETA_DOT] = velocity[p] if n_vel else math.nan
                row[I_TAU_E] = effort[e]
                if not (math.isfinite(row[I_THETA]) and math.isfinite(row[I_TAU_E])):
                    fault = 'position or effort not finite'
            if fault:  # not used this tick; shown as unknown in controller_state
                row[I_THETA] = row[I_THETA_DOT] = row[I_TAU_E] = math.nan
            self.faults[i] = fault
            row[I_VALID] = 0.0 if fault else 1.0
            row[I_USE_APPLIED] = 0.0  # a robot's effort is measured, not the applied command

    def reference(self, data: bytes):
        """Return (lockstep step index or None, values) of a reference message."""
        try:
            dims, values = self._refs(data)
        except ValueError:
            return None, ()
        return next((d.size for d in dims if d.label == LOCKSTEP_STEP), None), values

    def publish(self, taus, stamp_ns: int, state, step: int | None) -> bytes:
        """Publish the effort commands in joints order; return their bytes."""
        frame = self._cmd
        frame['data'][:] = taus
        if self._lockstep:
            frame['layout.dim.1.size'][...] = 0 if step is None else step
        data = frame.data()
        self._pub.publish(data)
        return data

    def republish(self, data: bytes) -> None:
        """Send a command again (lockstep: the actuator re-sent its state)."""
        self._pub.publish(data)

    def destroy(self, node) -> None:
        """Destroy the command publisher."""
        node.destroy_publisher(self._pub)


def make_io(interface: str, node, joints, out_qos, settings):
    """Return the interface profile object of ``interface`` ('mrfob' or 'joint_state')."""
    cls = {'mrfob': MrfobIO, 'joint_state': JointStateIO}[interface]
    return cls(node, joints, out_qos, settings)
