"""The six-joint SEA arm on MuJoCo as a node, in the ros2_control profile (`arm` executable).

Each joint is the paper's eq. (1) on the arm's chain under gravity, the tool touching a
surface whose stiffness can switch (:mod:`mrfob_sim.core.arm`, docs/arm.md). The node is I/O
around :class:`~mrfob_sim.core.arm.plant.ArmPlant`, driven by the drivers of the one-joint
actuator node (:mod:`mrfob_sim.plant_timing`, through the adapter
:class:`~mrfob_sim.core.arm.joints.ArmJoints`): in real time plant time keeps wall time, each
command applies from the RK4 step after its arrival and is cut ``command_timeout`` after the
newest one (at once when every writer process of the commands is gone: ``watch_writers``);
in lockstep the node owns ``/clock`` and steps once the command of step k is in (a lockstep
run equals the offline runner, ``mrfob_tools.arm.runner``, bit for bit).

Interfaces, as a ros2_control robot with joint_state_broadcaster and an effort
ForwardCommandController:

- in: ``std_msgs/Float64MultiArray`` effort commands on ``commands_topic``, one value per joint
  in the order joint1 ... joint6 (a command of the wrong length or with a non-finite value is
  dropped with a warning), each clamped to the joint's ``tau_max`` by the plant's kernel;
- out every period: ``sensor_msgs/JointState`` on ``joint_states``: the entries ``<joint>``
  with the link side (position q, velocity q', effort tau_s = k (theta - q), the joint torque
  sensor) and ``<joint>_motor`` with the motor side (theta, theta', and as effort the mean
  torque the motor applied over the period), which the controller's ``theta_source`` reads;
- for whoever listens (always in lockstep; ``publish_ground_truth``): one
  ``mrfob_interfaces/SimGroundTruthArray`` on ``sim_ground_truth`` (friction torque, z and
  E_frc per joint at the period's start) and ``geometry_msgs/WrenchStamped`` on
  ``contact_wrench`` (the surface's force on the tool at its tip, world frame);
- ``/diagnostics`` once a second.

Parameters (:func:`mrfob_sim.arm_schemas.arm_schema`): per joint ``<joint>.J_m``, ``.k``,
the friction model, and ``.tau_max`` (live); the surface ``surface.k_e`` and ``surface.d_e``
(live: from the next period, the force kept continuous, the rest of the schedule dropped) and
its switches ``surface.schedule_*``; the timing parameters of the actuator node.
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import WrenchStamped

from mrfob_control.core.friction import friction_from_preset
from mrfob_control.interfaces import COMMAND_QOS
from mrfob_control.ros.cdr import Frame
from mrfob_control.ros.diagnostics import Diagnostics, GapMeter, RateMeter, Status
from mrfob_control.ros.parameters import add_named_validator, declare, reason, rejected
from mrfob_control.ros.runner import destroyed_on_failure, run_node
from mrfob_control.ros.scheduling import apply_scheduling
from mrfob_control.ros.timing import publisher_qos, Readers, state_qos
from mrfob_control.ros.writers import WriterProcesses
from mrfob_control.schema import joint_parameter
from mrfob_interfaces.msg import SimGroundTruthArray
from mrfob_sim.arm_schemas import arm_schema, SURFACE_SCHEDULE
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.arm import ARM_JOINTS, ArmJoints, ArmParams, ArmPlant, SurfaceParams, \
    SurfaceSchedule
from mrfob_sim.core.arm.joints import T_E_FRC, T_TAU_FRC, T_Z
from mrfob_sim.effort_commands import command_reader, read_effort_command
from mrfob_sim.plant_status import plant_status
from mrfob_sim.plant_timing import LockstepPlant, PlantNode, RealtimePlant
from mrfob_sim.schemas import FRICTION_OVERRIDES
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

__all__ = ['ArmNode', 'MOTOR_SUFFIX', 'main']

MOTOR_SUFFIX = '_motor'  # JointState entry of a joint's motor side: '<joint>_motor'
# Settable parameters the node reads on each period (the drivers read them off the node).
_LIVE = ('command_timeout', 'catch_up_limit', 'lockstep_resend', 'lockstep_timeout')
_SURFACE = ('surface.k_e', 'surface.d_e')


class _Joint:
    """What the drivers keep per joint: its name and whether its last command was clamped."""

    __slots__ = ('name', 'saturated')

    def __init__(self, name: str) -> None:
        self.name = name
        self.saturated = False


class ArmNode(PlantNode, Node):
    """Publish the arm's joint states and ground truth (and ``/clock`` in lockstep)."""

    @destroyed_on_failure
    def __init__(self, **kwargs) -> None:
        super().__init__('arm', **kwargs)
        self.joint_names = list(ARM_JOINTS)
        self.schema = arm_schema()
        p = declare(self, self.schema)
        for name in _LIVE:
            setattr(self, name, p[name])
        self.take_timing(p)
        lockstep = self.timing == 'lockstep'
        self.arm = ArmPlant(self._arm_params(p), self._schedule(p))
        self.plant = ArmJoints(self.arm)
        self._tau_max = [float(m) for m in self.arm.tau_max]  # [N m], as the kernel's
        # The arm's environment, the surface, is integrated in its plant: the drivers never
        # wait for or time out an environment over topics (their ``linked`` case).
        self.linked = self.arm
        self.joints = [_Joint(j) for j in self.joint_names]
        self.qos = state_qos(self.timing)
        out_qos = publisher_qos(self.timing)
        self.watch_writers = p['watch_writers'] and not lockstep
        self.writer_deaths = 0
        self.cmd_dead_ns = None  # wall time the command writer was known dead [ns]
        n = len(self.joint_names)
        names = self.joint_names + [j + MOTOR_SUFFIX for j in self.joint_names]
        self._joint_state_pub = self.create_publisher(JointState, 'joint_states', out_qos)
        self._joint_state = Frame(JointState, {'name': names, 'position': 2 * n,
                                               'velocity': 2 * n, 'effort': 2 * n})
        self._truth_pub = self._wrench_pub = None
        if self.publish_ground_truth:
            self._truth_pub = self.create_publisher(SimGroundTruthArray, 'sim_ground_truth',
                                                    out_qos)
            self._truth = Frame(SimGroundTruthArray, {'joint_names': self.joint_names,
                                                      'tau_frc': n, 'z': n, 'e_frc': n})
            self._wrench_pub = self.create_publisher(WrenchStamped, 'contact_wrench', out_qos)
            self._wrench = Frame(WrenchStamped, {'header.frame_id': 'world'})
            self._truth_readers = True if lockstep else Readers(self._truth_pub)
            self._wrench_readers = True if lockstep else Readers(self._wrench_pub)
        # The surface normal in the world: the contact force is F n.
        self._normal = self.arm.data.site_xmat[self.arm.index.surface].reshape(3, 3)[:, 2].copy()
        self._commands = command_reader()
        command_topic = p['commands_topic']
        on_cmd = self._on_command_lockstep if lockstep else self._on_command_realtime
        # raw: the values are read off the wire (no Float64MultiArray object per command)
        self.create_subscription(Float64MultiArray, command_topic, on_cmd,
                                 self.qos if lockstep else COMMAND_QOS, raw=True)
        self._cmd_writers = WriterProcesses(self, command_topic) if self.watch_writers else None
        add_named_validator(self, self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.rate = RateMeter()
        self.command_gaps = GapMeter()
        self._saturated = 0  # joint periods with a clamped command since the last report
        self.behind_warned = False
        self.driver = LockstepPlant(self) if lockstep else RealtimePlant(self)
        if not lockstep:
            Diagnostics(self, self._diagnostics)
        apply_scheduling(self, p['sched_priority'], p['cpu_affinity'])
        s = self.arm.surface
        surfaces = ', then '.join(f'k_e {q.k_e:g} N/m, d_e {q.d_e:g} N s/m'
                                  + (f' from {t:g} s' if t else '')
                                  for t, q in zip(s.times, s.params, strict=True))
        self.get_logger().info(
            f'ready: {self.timing} at {p["rate_hz"]:g} Hz, six SEA joints on MuJoCo (RK4 step '
            f'{self.h:g} s, {self.n_sub} per period), tau_max '
            f'{", ".join(f"{m:g}" for m in self.arm.tau_max)} N m, surface {surfaces}, '
            + (f'command_timeout {self.command_timeout:g} s, watch_writers '
               f'{str(self.watch_writers).lower()}' if not lockstep else
               f'lockstep_timeout {self.lockstep_timeout:g} s'
               + (f', duration {self.duration:g} s' if self.duration else '')))

    def destroy_node(self) -> None:
        """Stop the driver, then destroy the node."""
        self.driver.stop()
        super().destroy_node()

    # ---------------------------------------------------------------- parameters
    def _name(self, joint: str, name: str) -> str:
        return joint_parameter(self.joint_names, joint, name)

    def _arm_params(self, p: dict) -> ArmParams:
        actuators, frictions = [], []
        for j in self.joint_names:
            v = {n: p[self._name(j, n)] for n in ('J_m', 'k', 'tau_max', 'friction_model',
                                                   'friction_preset')}
            overrides = {n: p[self._name(j, 'friction.' + n)] for n in FRICTION_OVERRIDES
                         if not math.isnan(p[self._name(j, 'friction.' + n)])}
            try:  # ValueError naming the override that does not apply to the model
                frictions.append(friction_from_preset(v['friction_model'],
                                                      v['friction_preset'], **overrides))
            except ValueError as exc:
                msg = f'{j}: {exc}'
                raise ValueError(msg) from None
            actuators.append(ActuatorParams(J_m=v['J_m'], k=v['k'], tau_max=v['tau_max']))
        if len(p['contact_pose']) != len(self.joint_names):
            msg = (f'contact_pose needs one angle per joint ({len(self.joint_names)}), got '
                   f'{len(p["contact_pose"])}')
            raise ValueError(msg)
        return ArmParams(actuators=tuple(actuators), frictions=tuple(frictions),
                         contact_pose=tuple(p['contact_pose']), surface_tilt=p['surface_tilt'],
                         surface_offset=p['surface_offset'], h=p['h'])

    def _array(self, name: str) -> list[float]:
        try:
            return list(self.get_parameter(name).value or [])
        except ParameterUninitializedException:  # declared without a value: no switches
            return []

    def _schedule(self, p: dict) -> SurfaceSchedule:
        """Return the surface from t = 0 and its switches (``surface.schedule_*``)."""
        t, k_e, d_e = (self._array(n) for n in SURFACE_SCHEDULE)
        if not len(t) == len(k_e) == len(d_e):
            msg = (f'surface.schedule_t, surface.schedule_k_e and surface.schedule_d_e need as '
                   f'many entries, got {len(t)}, {len(k_e)}, {len(d_e)}')
            raise ValueError(msg)
        first = SurfaceParams(k_e=p['surface.k_e'], d_e=p['surface.d_e'])
        return SurfaceSchedule((0.0, *map(float, t)),
                               (first, *(SurfaceParams(k, d) for k, d in zip(k_e, d_e,
                                                                             strict=True))))

    def _validate(self, parameters) -> SetParametersResult:
        return rejected(reason(self.schema, parameters))

    def _apply(self, parameters) -> None:
        surface = False
        for p in parameters:
            if p.name in _LIVE:
                setattr(self, p.name, p.value)
            if p.name == 'catch_up_limit' and self.timing == 'realtime':
                self.driver.clock.set_limit(p.value)
            surface |= p.name in _SURFACE
            for j, joint in enumerate(self.joint_names):
                if p.name == self._name(joint, 'tau_max'):
                    self.arm.tau_max[j] = self._tau_max[j] = p.value
        if surface:  # between two periods (one executor thread): from the next one on
            self.arm.set_surface(SurfaceParams(k_e=self.get_parameter('surface.k_e').value,
                                               d_e=self.get_parameter('surface.d_e').value))
            self.get_logger().info(f'surface from t = {self.arm.t:.4f} s: '
                                   f'{self.arm.surface_params}')

    # ---------------------------------------------------------------- the drivers' hooks
    def subscribers(self) -> int:
        """Return the readers of joint_states (lockstep's wait_for_subscribers)."""
        return self._joint_state_pub.get_subscription_count()

    def before_advance(self, span: float) -> None:
        """Nothing to prepare: the surface is part of the plant."""

    def after_advance(self, span: float, stamp_ns: int) -> None:
        """Nothing to follow: no environment node."""

    def check_writers(self, now_ns: int) -> None:
        """Mark the command dead at ``now_ns`` when its every writer process is gone (realtime)."""
        if self._cmd_writers is not None and self.cmd_dead_ns is None:
            self._cmd_writers.refresh()
            if self._cmd_writers.all_dead():
                self.writer_deaths += 1
                self.get_logger().warn('command: its writer process is gone; applying 0 N m')
                self.cmd_dead_ns = now_ns

    # ---------------------------------------------------------------- publishing
    def publish_truth(self, stamp_ns: int) -> None:
        """Publish the truth rows of the last advance (at the period's start, ``stamp_ns``)."""
        if self._truth_pub is None or not self._truth_readers:
            return
        frame, truth = self._truth, self.plant.truth
        frame['header.stamp.sec'][...] = stamp_ns // 1_000_000_000
        frame['header.stamp.nanosec'][...] = stamp_ns % 1_000_000_000
        frame['tau_frc'][:] = truth[T_TAU_FRC]
        frame['z'][:] = truth[T_Z]
        frame['e_frc'][:] = truth[T_E_FRC]
        self._truth_pub.publish(frame.data())

    def publish_states(self, stamp_ns: int, flags, latency: float, q=None,
                       t_rel: float = 0.0) -> None:
        """Publish the joint states at ``stamp_ns`` (and the contact wrench, for its readers).

        ``flags`` per joint (command_timeout, saturated, environment_lost) go to
        /diagnostics; ``latency``, ``q`` and ``t_rel`` are the one-joint plant's (unused here).
        """
        arm, n = self.arm, len(self.joints)
        self._saturated += sum(1 for f in flags if f[1])
        sec, nanosec = stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000
        frame = self._joint_state
        frame['header.stamp.sec'][...] = sec
        frame['header.stamp.nanosec'][...] = nanosec
        position, velocity, effort = frame['position'], frame['velocity'], frame['effort']
        position[:n], position[n:] = arm.q, arm.theta
        velocity[:n], velocity[n:] = arm.q_dot, arm.theta_dot
        effort[:n], effort[n:] = arm.tau_s, self.plant.applied
        self._joint_state_pub.publish(frame.data())
        if self._wrench_pub is not None and self._wrench_readers:
            w = self._wrench
            w['header.stamp.sec'][...] = sec
            w['header.stamp.nanosec'][...] = nanosec
            f = arm.F
            w['wrench.force.x'][...] = f * self._normal[0]
            w['wrench.force.y'][...] = f * self._normal[1]
            w['wrench.force.z'][...] = f * self._normal[2]
            self._wrench_pub.publish(w.data())

    # ---------------------------------------------------------------- commands
    def _flagged(self, values) -> tuple[tuple, list[bool]]:
        """Return the command and which joints it saturates (the plant's kernel clamps it).

        Plain Python on six floats: numpy's clip took 18 us per command here.
        """
        return values, [abs(v) > m for v, m in zip(values, self._tau_max, strict=True)]

    def _on_command_realtime(self, data) -> None:
        _, values = read_effort_command(self._commands, data, self.joint_names,
                                        self.get_logger())
        if values is None:
            return
        now_ns = time.time_ns()
        self.command_gaps.arrive(now_ns)
        # reliable and in order (no stamp): the newest received is the newest sent
        self.driver.on_command(*self._flagged(values), now_ns)
        if self.cmd_dead_ns is not None:  # a dead process sends nothing: a live writer again
            self.get_logger().info('command: a live writer again')
            self.cmd_dead_ns = None

    def _on_command_lockstep(self, data) -> None:
        k, values = read_effort_command(self._commands, data, self.joint_names,
                                        self.get_logger())
        if values is not None and k is not None:
            self.driver.on_command(k, *self._flagged(values))

    # ---------------------------------------------------------------- diagnostics
    def _diagnostics(self) -> list[Status]:
        def extra(_now_ns: int) -> dict:
            saturated, self._saturated = self._saturated, 0
            surface = self.arm.surface_params
            return {'saturated joint periods': saturated, 'contact force [N]': self.arm.F,
                    'gap [m]': float(self.arm.contact[1]), 'surface k_e [N/m]': surface.k_e,
                    'surface d_e [N s/m]': surface.d_e}
        return plant_status(self, extra, 'command timeout' if self.driver.timed_out else None)


def main(args=None) -> None:
    """Run the arm node."""
    run_node(ArmNode, args)


if __name__ == '__main__':
    main()
