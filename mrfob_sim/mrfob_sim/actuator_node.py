"""Simulated series-elastic actuator node: eq. (1) with friction, spring and torque limit.

    J_m theta'' = tau_m - tau_e - tau_frc,   tau_e = k (theta - q)

One SEA per joint of ``joints`` (:mod:`mrfob_sim.sim_joint`), all advanced in one kernel call
per period (:class:`mrfob_sim.core.joints.PlantJoints`: RK4 sub-steps of ``h``, the command
held), with the command clamped to +-``tau_max`` and zero torque when commands stop. The
spring's other end is the environment node's: integrated in the same kernel when both run in
one process (:mod:`mrfob_sim.plant_link`), else its published q, q' (the split couplings of
:mod:`mrfob_sim.core.integrator`). Measurement noise (``noise.theta``, ``noise.theta_dot``,
``noise.tau_e`` > 0, :mod:`mrfob_sim.core.sensor_noise`) is added to what the sensors report;
the physics keeps the exact state, which the joint then also publishes on ``sim_coupling``
for an environment node apart (started with ``-r actuator_state:=sim_coupling``).

Interfaces (``interface``):

- ``mrfob`` (one joint): ``mrfob_interfaces/TorqueCommand`` on ``tau_m_cmd`` in;
  ``actuator_state`` and ``sim_ground_truth`` (true friction torque and dissipated energy,
  eq. 19) out every period.
- ``joint_state`` (the ros2_control conventions, N joints): ``std_msgs/Float64MultiArray``
  effort commands on ``commands_topic`` in ``joints`` order (a command of the wrong length or
  with a non-finite value is dropped, as a ForwardCommandController drops it, with a
  warning); ``sensor_msgs/JointState`` on ``joint_states`` (position theta, velocity theta',
  effort tau_e) and one ``SimGroundTruthArray`` on ``sim_ground_truth`` out every period;
  each joint's ``<joint>/actuator_state`` only apart, where it is the environment's coupling.

Ground truth is built only while someone listens. Timing (``timing``): the real-time and the
lockstep drivers of :mod:`mrfob_sim.plant_timing`. In real time the processes of the
command's and the environment's writers on this host are watched (``watch_writers``,
:mod:`mrfob_control.ros.writers`): when every writer process of an input is gone, the cut
falls at once (flagged, warned once) without waiting for the timeout; a late but live writer
is left to the timeouts, however loaded the machine.
"""

from __future__ import annotations

import time

import numpy as np

from mrfob_control.interfaces import COMMAND_QOS
from mrfob_control.ros.cdr import Frame
from mrfob_control.ros.diagnostics import Diagnostics, GapMeter, RateMeter, Status
from mrfob_control.ros.parameters import add_named_validator, declare, descriptor, reason, \
    rejected
from mrfob_control.ros.runner import destroyed_on_failure, run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import ns_from_stamp, publisher_qos, Readers, state_qos
from mrfob_control.ros.wire import create_fast_subscription
from mrfob_control.ros.writers import WriterProcesses
from mrfob_control.schema import check_joint_names, joint_parameter
from mrfob_interfaces.msg import SimGroundTruthArray, TorqueCommand
from mrfob_sim.core.integrator import X_Q, X_THETA, X_THETA_DOT
from mrfob_sim.core.joints import PlantJoints, T_E_FRC, T_TAU_FRC, T_Z
from mrfob_sim.effort_commands import command_reader, read_effort_command
from mrfob_sim.plant_clock import MAX_EXTRAPOLATION
from mrfob_sim.plant_link import PlantLink
from mrfob_sim.plant_status import plant_status
from mrfob_sim.plant_timing import LockstepPlant, PlantNode, RealtimePlant
from mrfob_sim.schemas import ACTUATOR_JOINT, actuator_schema
from mrfob_sim.sim_joint import SimJoint
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

# Settable parameters the node reads on each period.
_LIVE = ('command_timeout', 'environment_timeout', 'catch_up_limit', 'lockstep_resend',
         'lockstep_timeout')


class ActuatorNode(PlantNode, Node):
    """Publish each joint's state and ground truth (and ``/clock`` in lockstep)."""

    @destroyed_on_failure
    def __init__(self, **kwargs) -> None:
        super().__init__('actuator', **kwargs)
        base = actuator_schema(['joint1'])
        joints = self.declare_parameter('joints', base['joints'].default,
                                        descriptor(base['joints'])).value
        self.joint_names = check_joint_names(joints, reserved=base.names)
        self.schema = actuator_schema(self.joint_names)
        p = declare(self, self.schema)
        self.interface = p['interface']
        if self.interface == 'mrfob' and len(self.joint_names) != 1:
            msg = (f'interface mrfob drives one joint, got joints = {self.joint_names}; use '
                   'interface joint_state for several')
            raise ValueError(msg)
        for name in _LIVE:
            setattr(self, name, p[name])
        self.take_timing(p)
        self.coupling_name = p['coupling']
        self.qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        lockstep = self.timing == 'lockstep'
        # Realtime: a writer's dead process is known when it is gone (docs/reliability.md,
        # "Dead writers"); lockstep waits for every input.
        self.watch_writers = p['watch_writers'] and not lockstep
        self.writer_deaths = 0
        self.cmd_dead_ns = None  # wall time the command writer was known dead [ns]
        mrfob = self.interface == 'mrfob'
        self.joints = [SimJoint(self, self.joint_names, j, self._joint_values(j), out_qos,
                                truth=mrfob and self.publish_ground_truth,
                                seed=p['noise.seed'] + i, always=lockstep)
                       for i, j in enumerate(self.joint_names)]
        self.plant = PlantJoints([j.params for j in self.joints],
                                 [j.friction for j in self.joints], self.coupling_name, self.h)
        self.linked = None  # the environment node when coupled in memory
        self._env_index: list[int] = []
        on_cmd = self._on_command_lockstep if lockstep else self._on_command_realtime
        self._joint_state = self._truth_array = None
        if mrfob:
            command_topic = 'tau_m_cmd'
            create_fast_subscription(self, TorqueCommand, command_topic, on_cmd, self.qos)
        else:
            names = list(self.joint_names)
            self._joint_state_pub = self.create_publisher(JointState, 'joint_states', out_qos)
            self._joint_state = Frame(JointState, {'name': names, 'position': len(names),
                                                   'velocity': len(names),
                                                   'effort': len(names)})
            if self.publish_ground_truth:
                self._truth_pub = self.create_publisher(SimGroundTruthArray, 'sim_ground_truth',
                                                        out_qos)
                self._truth_readers = Readers(self._truth_pub) if not lockstep else True
                self._truth_array = Frame(SimGroundTruthArray, {
                    'joint_names': names, 'tau_frc': len(names), 'z': len(names),
                    'e_frc': len(names)})
            self._commands = command_reader()
            # raw: the values are read off the wire (no Float64MultiArray object per command)
            command_topic = p['commands_topic']
            self.create_subscription(Float64MultiArray, command_topic, on_cmd,
                                     self.qos if lockstep else COMMAND_QOS, raw=True)
        self._cmd_writers = WriterProcesses(self, command_topic) if self.watch_writers else None
        self._apart()
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.rate = RateMeter()
        self.command_gaps = GapMeter()
        # One meter per joint, as the environment cut is per joint: with one meter for all, a
        # silent joint's gap was hidden by the other joints' arrivals.
        self._environment_gaps = {j.name: GapMeter() for j in self.joints}
        self.behind_warned = False
        self.driver = LockstepPlant(self) if lockstep else RealtimePlant(self)
        if not lockstep:
            Diagnostics(self, self._diagnostics)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        joints_text = '; '.join(f'{j.name}: {j.description}, tau_max {j.tau_max:g} N m'
                                for j in self.joints)
        self.get_logger().info(
            f'ready: {self.timing} at {p["rate_hz"]:g} Hz, interface {self.interface}, '
            f'{joints_text}, '
            + (f'command_timeout {self.command_timeout:g} s, environment_timeout '
               f'{self.environment_timeout:g} s, watch_writers '
               f'{str(self.watch_writers).lower()}' if not lockstep else
               f'lockstep_timeout {self.lockstep_timeout:g} s'
               + (f', duration {self.duration:g} s' if self.duration else '')))
        self._link = PlantLink.join(self, 'actuator')

    def destroy_node(self) -> None:
        """Stop the driver, leave the plant link, then destroy the node."""
        self.driver.stop()
        self._link.leave(self)
        super().destroy_node()

    @property
    def tau_max(self) -> float:
        """The first joint's torque limit [N m] (the single-joint node's ``tau_max``)."""
        return self.joints[0].tau_max

    # ---------------------------------------------------------------- parameters
    def _joint_values(self, joint: str) -> dict:
        return {s.name: self.get_parameter(joint_parameter(self.joint_names, joint, s.name))
                .value for s in ACTUATOR_JOINT}

    def _validate(self, parameters) -> SetParametersResult:
        return rejected(reason(self.schema, parameters))

    def _apply(self, parameters) -> None:
        for p in parameters:
            if p.name in _LIVE:
                setattr(self, p.name, p.value)
            if p.name == 'catch_up_limit' and self.timing == 'realtime':
                self.driver.clock.set_limit(p.value)
            for j in self.joints:
                if p.name == joint_parameter(self.joint_names, j.name, 'tau_max'):
                    j.tau_max = p.value

    # ---------------------------------------------------------------- coupling
    def _apart(self) -> None:
        """Take each joint's environment from its environment_state topic."""
        on_env = self._on_environment_lockstep if self.timing == 'lockstep' \
            else self._on_environment_realtime
        for j in self.joints:
            j.subscribe_environment(self.qos, on_env)
            j.writers = WriterProcesses(self, j.env_sub.topic_name) \
                if self.watch_writers else None

    def on_linked(self, environment) -> dict:
        """Integrate the environment node of this process here; return the shared rows."""
        for j in self.joints:
            j.unsubscribe_environment()
            j.env_in.value, j.env_dead_ns = (0.0, 0.0, None), None
        self.linked = environment
        self._env_index = [environment.joint_names.index(j.name) for j in self.joints]
        self.plant.linked = True
        self.plant.env_k[:] = [environment.joints[i].sim.k for i in self._env_index]
        if self.timing == 'lockstep':
            self.driver.relink()
        return {j.name: self.plant.x[i] for i, j in enumerate(self.joints)}

    def on_unlinked(self) -> None:
        """Take the environment's states from topics again (its node is gone)."""
        self.linked = None
        self.plant.linked = False
        now_ns = time.time_ns()
        for i, j in enumerate(self.joints):
            # Until the first state over topics: the last q, q' held, and the environment
            # timeout running from now (a removed environment is lost after it, as apart).
            j.env_in.value = (float(self.plant.x[i, X_Q]), 0.0, None)
            j.env_in.arrival = now_ns
        self._apart()
        if self.timing == 'lockstep':
            self.driver.relink()

    def subscribers(self) -> int:
        """Return the fewest readers of any joint's state (lockstep's wait_for_subscribers)."""
        if self.interface == 'joint_state':
            return self._joint_state_pub.get_subscription_count()
        return min(j.state_pub.get_subscription_count() for j in self.joints)

    def before_advance(self, span: float) -> None:
        """Linked: the environment parameters in force over the next ``span`` [s]."""
        env = self.linked
        if env is not None:
            for i, k in enumerate(self._env_index):
                self.plant.env_p[i] = env.span_params(k, span)

    def after_advance(self, span: float, stamp_ns: int) -> None:
        """Linked: the environment's time moved on by ``span`` [s]; it publishes its states."""
        if self.linked is not None:
            self.linked.advanced(span, stamp_ns)

    # ---------------------------------------------------------------- publishing
    def publish_truth(self, stamp_ns: int) -> None:
        """Publish the truth rows the last advance wrote (at the period's start, stamp_ns)."""
        if not self.publish_ground_truth:
            return
        truth = self.plant.truth
        if self._truth_array is None:
            for j, joint in enumerate(self.joints):
                joint.publish_truth(stamp_ns, float(truth[j, T_TAU_FRC]), float(truth[j, T_Z]),
                                    float(truth[j, T_E_FRC]))
        elif self._truth_readers:
            frame = self._truth_array
            frame['header.stamp.sec'][...] = stamp_ns // 1_000_000_000
            frame['header.stamp.nanosec'][...] = stamp_ns % 1_000_000_000
            frame['tau_frc'][:] = truth[:, T_TAU_FRC]
            frame['z'][:] = truth[:, T_Z]
            frame['e_frc'][:] = truth[:, T_E_FRC]
            self._truth_pub.publish(frame.data())

    def publish_states(self, stamp_ns: int, flags, latency: float, q=None,
                       t_rel: float = 0.0) -> None:
        """Publish every joint's state at ``stamp_ns`` (flags per joint, see SimJoint).

        The spring's other end: ``q`` per joint if given (lockstep, apart), linked the
        environment's row, apart in real time the partner's newest q run on along q' by
        its age plus ``t_rel`` [s] (split_extrapolate).
        """
        plant = self.plant
        x, act_p = plant.x, plant.act_p
        apart_topics = self.interface == 'mrfob' or self.linked is None
        extrapolate = self.coupling_name == 'split_extrapolate'
        for j, joint in enumerate(self.joints):
            if q is not None:
                qj = q[j]
            elif self.linked is not None:
                qj = x[j, X_Q]
            else:
                qj = plant.partner[j, 0]
                if extrapolate and plant.age0[j] >= 0.0:
                    qj += plant.partner[j, 1] * min(plant.age0[j] + t_rel, MAX_EXTRAPOLATION)
            theta, theta_dot = float(x[j, X_THETA]), float(x[j, X_THETA_DOT])
            tau_e = float(act_p[j, 1] * (x[j, X_THETA] - qj))
            joint.publish_state(stamp_ns, theta, theta_dot, tau_e, float(plant.applied[j]),
                                flags[j], latency, send=apart_topics)
        frame = self._joint_state
        if frame is not None:
            frame['header.stamp.sec'][...] = stamp_ns // 1_000_000_000
            frame['header.stamp.nanosec'][...] = stamp_ns % 1_000_000_000
            frame['position'][:] = [j.measured[0] for j in self.joints]
            frame['velocity'][:] = [j.measured[1] for j in self.joints]
            frame['effort'][:] = [j.measured[2] for j in self.joints]
            self._joint_state_pub.publish(frame.data())

    # ---------------------------------------------------------------- dead writers
    def check_writers(self, now_ns: int) -> None:
        """Mark an input dead at ``now_ns`` when its every writer process is gone (realtime)."""
        if self._cmd_writers is not None and self.cmd_dead_ns is None:
            self._cmd_writers.refresh()
            if self._cmd_writers.all_dead():
                self.cmd_dead_ns = self._died(now_ns, 'command')
        if self.linked is None:
            for j in self.joints:
                if j.writers is not None and j.env_dead_ns is None:
                    j.writers.refresh()
                    if j.writers.all_dead():
                        j.env_dead_ns = self._died(now_ns, f'{j.name} environment')

    def _died(self, now_ns: int, what: str) -> int:
        self.writer_deaths += 1
        self.get_logger().warn(f'{what}: its writer process is gone; applying 0 N m')
        return now_ns

    def _revived(self, dead_ns: int | None, what: str) -> None:
        """Clear a dead mark: a new sample came after it was set (a dead process sends none)."""
        if dead_ns is not None:
            self.get_logger().info(f'{what}: a live writer again')
        return None

    # ---------------------------------------------------------------- commands
    def _command(self, msg) -> tuple[int | None, tuple | None]:
        """Return (lockstep step index, per-joint torques) of a command (None: dropped)."""
        if self.interface == 'mrfob':
            return self.clock.step(msg.header.stamp), (msg.tau_m,)
        return read_effort_command(self._commands, msg, self.joint_names, self.get_logger())

    def _clamped(self, values) -> tuple[np.ndarray, np.ndarray]:
        logger = self.get_logger()
        out = [j.clamp(v, logger) for j, v in zip(self.joints, values, strict=True)]
        return np.array([v for v, _ in out]), np.array([s for _, s in out], dtype=bool)

    def _on_command_realtime(self, msg) -> None:
        driver = self.driver
        if self.cmd_dead_ns is not None and self.interface == 'mrfob' and \
                ns_from_stamp(msg.header.stamp) <= self.cmd_dead_ns:
            # Sent before its writer was known dead, taken after (it was queued): applying it
            # would undo the cut, and it says nothing of a live writer (likely how a removed
            # controller's queued command brought torque back for up to command_timeout after
            # the cut, once in a full test run). Stamps and the mark are wall time: one host,
            # or clocks synchronised to within a restart (a restarted writer's are later; its
            # alive event revives it anyway).
            return
        _, values = self._command(msg)
        if values is None:
            return
        now_ns = time.time_ns()
        self.command_gaps.arrive(now_ns)
        if self.interface == 'mrfob':
            # A delayed command (stamp older than the newest one) must not replace a newer
            # one: a burst of late messages would otherwise replay old torques.
            stamp = ns_from_stamp(msg.header.stamp)
            if stamp < driver.cmd_stamp:
                return
            driver.cmd_stamp = stamp
            source = ns_from_stamp(msg.state_stamp)
            if source:
                driver.loop_latency = (now_ns - source) * 1e-9
        # joint_state: no stamp; reliable and in order, the newest received is the newest sent
        driver.on_command(*self._clamped(values), now_ns)
        if self.cmd_dead_ns is not None:
            self.cmd_dead_ns = self._revived(self.cmd_dead_ns, 'command')

    def _on_command_lockstep(self, msg) -> None:
        k, values = self._command(msg)
        if values is not None and k is not None:
            self.driver.on_command(k, *self._clamped(values))

    def _on_environment_realtime(self, joint: SimJoint, msg) -> None:
        now_ns = time.time_ns()
        self._environment_gaps[joint.name].arrive(now_ns)
        if joint.offer_environment(msg, now_ns) and joint.env_dead_ns is not None:
            joint.env_dead_ns = self._revived(joint.env_dead_ns, f'{joint.name} environment')

    def _on_environment_lockstep(self, joint: SimJoint, msg) -> None:
        self.driver.on_environment(joint.name, self.clock.step(msg.header.stamp), msg.q,
                                   msg.q_dot)

    # ---------------------------------------------------------------- diagnostics
    def _diagnostics(self) -> list[Status]:
        def extra(now_ns: int) -> dict:
            env_gaps = {name: m.take(now_ns) for name, m in self._environment_gaps.items()}
            # the longest of any one joint's: what environment_timeout must exceed
            return {'longest environment gap [s]': max(env_gaps.values()),
                    'longest environment gap ever [s]': max(
                        m.longest for m in self._environment_gaps.values()),
                    **self._joint_gaps(env_gaps),
                    'environment lost': self.driver.env_lost,
                    'coupled in memory': self.linked is not None}
        cut = ('command timeout' if self.driver.timed_out else
               'environment lost' if self.driver.env_lost else None)
        return plant_status(self, extra, cut)

    def _joint_gaps(self, env_gaps: dict[str, float]) -> dict[str, float]:
        """Several joints: each one's longest environment gap [s] of the window, and ever."""
        if len(self.joints) == 1:
            return {}
        out = {}
        for name, gap in env_gaps.items():
            out[f'{name}: longest environment gap [s]'] = gap
            out[f'{name}: longest environment gap ever [s]'] = \
                self._environment_gaps[name].longest
        return out


def main(args=None) -> None:
    """Run the actuator node."""
    run_node(ActuatorNode, args)


if __name__ == '__main__':
    main()
