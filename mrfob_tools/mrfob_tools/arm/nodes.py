"""The arm experiment through the ROS nodes: their parameters, a lockstep run, the bag read back.

:func:`arm_node_parameters` maps a protocol and one controller to the parameters of the arm
node, the outer loop node and the controller node (the controller in the ros2_control
profile, an MR-FOB per joint reading ``<joint>_motor`` for theta, theta'), so that a lockstep
run through the nodes computes what :func:`mrfob_tools.arm.runner.run_arm` computes offline;
``ros2 run mrfob_tools presets`` writes them as the ``arm`` preset. :func:`run_arm_nodes`
builds the three nodes (and the recorder) in one process on one executor and spins them
until the arm ends the run; :func:`read_arm_bag` turns the bag into an
:class:`~mrfob_tools.arm.runner.ArmRun`.
"""

from __future__ import annotations

from collections.abc import Callable
import dataclasses
from pathlib import Path
import time

import numpy as np

from mrfob_tools.arm.protocol import ArmController, ArmProtocol, force_profile, \
    surface_schedule
from mrfob_tools.arm.runner import ArmRun, JOINT_FIELDS

__all__ = ['ARM_NODES', 'arm_node_parameters', 'friction_parameters', 'read_arm_bag',
           'run_arm_nodes']

# The nodes of the arm, in the order they are built: the arm, which starts a lockstep run,
# last.
ARM_NODES = ('controller', 'outer_loop', 'arm')


def friction_parameters(friction) -> dict:
    """Return the arm node's parameters of one joint's friction model (model, preset, overrides).

    The preset is Table I's validation column (the simulation column for LuGre, which only it
    gives); every value that differs from the preset's is an override.
    """
    from mrfob_control.core.friction import (
        CoulombFriction,
        friction_from_preset,
        LuGreFriction,
        NoFriction,
        StribeckFriction,
        ViscousFriction,
    )

    names = {NoFriction: 'none', ViscousFriction: 'viscous', CoulombFriction: 'coulomb',
             StribeckFriction: 'stribeck', LuGreFriction: 'lugre'}
    model = names[type(friction)]
    preset = 'simulation' if model == 'lugre' else 'validation'
    base = friction_from_preset(model, preset)
    out = {'friction_model': model, 'friction_preset': preset}
    for f in dataclasses.fields(friction):
        value = getattr(friction, f.name)
        if f.name != 'code' and value != getattr(base, f.name):
            out[f'friction.{f.name}'] = float(value)
    return out


def arm_node_parameters(protocol: ArmProtocol, controller: ArmController, *,
                        timing: str = 'lockstep', duration: float | None = None
                        ) -> dict[str, dict]:
    """Return {node: {parameter: value}} of the arm, outer loop and controller nodes.

    ``duration`` [s] (lockstep): where the arm ends the run (None: the protocol's).
    """
    from mrfob_control.schema import joint_parameter
    from mrfob_sim.core.arm import ARM_JOINTS
    from mrfob_sim.arm_node import MOTOR_SUFFIX
    from mrfob_tools.stack import controller_parameters

    arm = protocol.arm
    joints = list(ARM_JOINTS)
    schedule = surface_schedule(protocol)
    first, rest = schedule.params[0], schedule.params[1:]
    arm_p = {'timing': timing, 'rate_hz': protocol.rate_hz, 'h': arm.h,
             'contact_pose': list(arm.contact_pose), 'surface_tilt': arm.surface_tilt,
             'surface_offset': arm.surface_offset, 'surface.k_e': first.k_e,
             'surface.d_e': first.d_e}
    if rest:
        arm_p.update({'surface.schedule_t': [float(t) for t in schedule.times[1:]],
                      'surface.schedule_k_e': [p.k_e for p in rest],
                      'surface.schedule_d_e': [p.d_e for p in rest]})
    arm_p['duration'] = float(protocol.duration if duration is None else duration)
    for j, a, f in zip(joints, arm.actuators, arm.frictions, strict=True):
        arm_p.update({joint_parameter(joints, j, k): v for k, v in
                      {'J_m': a.J_m, 'k': a.k, 'tau_max': a.tau_max,
                       **friction_parameters(f)}.items()})
    hold, push = protocol.hold, protocol.push
    loop = {'timing': timing, 'rate_hz': protocol.rate_hz,
            'contact_pose': list(arm.contact_pose), 'surface_tilt': arm.surface_tilt,
            'mass_scale': [float(s) for s in (protocol.mass_scale or (1.0,) * len(joints))],
            'hold.K_t': hold.K_t, 'hold.D_t': hold.D_t, 'hold.K_r': hold.K_r,
            'hold.D_r': hold.D_r, 'push.step_levels': list(push.step_levels),
            'push.step_duration': push.step_duration, 'push.sine_offset': push.sine_offset,
            'push.sine_amplitude': push.sine_amplitude,
            'push.sine_frequency': push.sine_frequency, 'push.sine_duration': push.sine_duration}
    ctrl = {'timing': timing, 'rate_hz': protocol.rate_hz, 'joints': joints,
            'interface': 'joint_state'}
    if len(controller.joints) != len(joints):
        msg = f'controller {controller.label!r} has {len(controller.joints)} joints, not 6'
        raise ValueError(msg)
    for j, c, a in zip(joints, controller.joints, arm.actuators, strict=True):
        ctrl.update({joint_parameter(joints, j, k): v for k, v in
                     {**controller_parameters(c, a), 'theta_source': j + MOTOR_SUFFIX}.items()})
    return {'arm': arm_p, 'outer_loop': loop, 'controller': ctrl}


def run_arm_nodes(protocol: ArmProtocol, controller: ArmController, bag: Path | None = None,
                  *, duration: float | None = None, timeout: float = 600.0,
                  progress: Callable[[float], None] | None = None, drain: float = 0.3) -> str:
    """Run the three nodes in lockstep in this process, recording ``bag`` (MCAP) if given.

    Returns the recorder's summary line ('' without a bag). RuntimeError if the run does not
    end within ``timeout`` [s] of wall time; ``progress(t)`` gets the simulation time about
    once a second.
    """
    import rclpy
    from rclpy.parameter import Parameter

    from mrfob_control.controller_node import ControllerNode
    from mrfob_control.ros.runner import spin_nodes
    from mrfob_sim.arm_node import ArmNode
    from mrfob_sim.outer_loop_node import OuterLoopNode

    params = arm_node_parameters(protocol, controller, timing='lockstep', duration=duration)
    # An exact run never takes a zero-torque step because the machine was slow.
    params['arm']['lockstep_timeout'] = 60.0
    context = rclpy.Context()
    rclpy.init(context=context)
    nodes, recorder, writer = [], None, None

    def overrides(name):
        return [Parameter(k, value=v) for k, v in params[name].items()]

    try:
        controller_node = ControllerNode(context=context,
                                         parameter_overrides=overrides('controller'))
        nodes += [controller_node,
                  OuterLoopNode(context=context, parameter_overrides=overrides('outer_loop'))]
        arm = ArmNode(context=context, parameter_overrides=overrides('arm'))
        nodes.append(arm)
        if bag is not None:
            from mrfob_tools.bag import BagWriter
            from mrfob_tools.record_node import RecordNode

            # After the nodes, before the spin (the arm starts the run from its first timer
            # callback): their topics are in this context's graph already, so the recorder
            # subscribes to them now and the bag holds every step from t = 0 (as compose).
            writer = BagWriter(bag, storage='mcap').open()
            recorder = RecordNode(writer, context=context, parameter_overrides=[
                Parameter('use_sim_time', value=True)])
            nodes.append(recorder)
        start = time.monotonic()
        last = [start]
        drain_until = []

        def done() -> bool:
            now = time.monotonic()
            if progress is not None and now - last[0] > 1.0:
                last[0] = now
                progress(arm.step * arm.period)
            if now - start > timeout:
                msg = (f'arm run stalled: t = {arm.step * arm.period:.4f} s after {timeout} s '
                       'wall time')
                raise RuntimeError(msg)
            finished = arm.finished and controller_node.last_step >= arm.step
            if finished and not drain_until:
                drain_until.append(now + drain)
            return finished and now >= drain_until[0]

        spin_nodes(nodes, until=done, timeout_sec=0.01, context=context)
    finally:
        for node in reversed(nodes):
            if node is not recorder:
                node.destroy_node()
        summary = ''
        if recorder is not None:
            recorder.close()
            summary = recorder.summary().splitlines()[0]
            recorder.destroy_node()
        elif writer is not None:
            writer.close()
        rclpy.try_shutdown(context=context)
    return summary


def _by_stamp(bag, topic: str, fields: tuple[str, ...], msg_type) -> dict[int, tuple]:
    """Return {stamp [ns]: the fields} of ``topic`` (a re-sent message counted once)."""
    from mrfob_control.ros.cdr import Reader

    reader = Reader(msg_type, ('header.stamp.sec', 'header.stamp.nanosec', *fields))
    out: dict[int, tuple] = {}
    for _, _, data in bag.messages([topic]):
        sec, nanosec, *values = reader(data)
        out.setdefault(sec * 1_000_000_000 + nanosec, tuple(values))
    return out


def read_arm_bag(bag_path: Path, protocol: ArmProtocol, label: str = '') -> ArmRun:
    """Return the run a lockstep bag of the arm's nodes holds, on the controller's ticks.

    Tick k is the joint state stamped t_k = k T and the controller's state of that tick;
    tau_m[k] is the motor effort of the state at t_k+1 (the torque applied over the period
    that ended there), E_frc and tau_frc the ground truth of period k; E_MR-FOB is
    accumulated from tau_frc_hat and theta as the offline runner does; F is the contact
    wrench along the surface normal. Not in the bag (NaN): the gap, E_env and the tool
    position.
    """
    from geometry_msgs.msg import WrenchStamped
    from mrfob_interfaces.msg import ControllerStateArray, SimGroundTruthArray
    from sensor_msgs.msg import JointState

    from mrfob_sim.core.arm.model import surface_frame
    from mrfob_tools.bag import open_bag

    bag = open_bag(bag_path)
    period_ns = round(protocol.period * 1e9)
    states = _by_stamp(bag, '/joint_states', ('position', 'velocity', 'effort'), JointState)
    control = _by_stamp(bag, '/controller_state', ('tau_ref', 'tau_frc_hat'),
                        ControllerStateArray)
    truth = _by_stamp(bag, '/sim_ground_truth', ('tau_frc', 'e_frc'), SimGroundTruthArray)
    wrench = _by_stamp(bag, '/contact_wrench', ('wrench.force.x', 'wrench.force.y',
                                                 'wrench.force.z'), WrenchStamped)
    n = 0
    while (n + 1) * period_ns in states and n * period_ns in control and \
            n * period_ns in truth:
        n += 1
    if n == 0:
        msg = f'{bag_path}: no complete tick (joint states, controller and ground truth)'
        raise ValueError(msg)
    nj = protocol.arm.n
    rec = {name: np.full((n, nj), np.nan) for name in JOINT_FIELDS}
    F = np.full(n, np.nan)
    normal, _ = surface_frame(protocol.arm.surface_tilt)
    for k in range(n):
        s = k * period_ns
        position, velocity, effort = states[s]
        rec['q'][k], rec['theta'][k] = position[:nj], position[nj:2 * nj]
        rec['q_dot'][k], rec['theta_dot'][k] = velocity[:nj], velocity[nj:2 * nj]
        rec['tau_s'][k] = effort[:nj]
        rec['tau_m'][k] = states[s + period_ns][2][nj:2 * nj]
        rec['tau_ref'][k], rec['tau_frc_hat'][k] = control[s]
        rec['tau_frc'][k], rec['E_frc'][k] = truth[s]
        if s in wrench:
            F[k] = float(np.dot(wrench[s], normal))
    e_mrfob = np.zeros(nj)
    theta_next = np.array(states[n * period_ns][0][nj:2 * nj])
    for k in range(n):
        rec['E_MRFOB'][k] = e_mrfob
        after = rec['theta'][k + 1] if k + 1 < n else theta_next
        e_mrfob = e_mrfob + rec['tau_frc_hat'][k] * (after - rec['theta'][k])
    t = np.arange(n) * protocol.period
    nan = np.full(n, np.nan)
    return ArmRun(label, t, force_profile(protocol, t), F, nan, nan.copy(),
                  np.full((n, 3), np.nan), **rec)

