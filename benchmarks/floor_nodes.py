"""What rclpy itself costs for the nodes' message pattern: bare nodes that only republish.

    scripts/in_env python benchmarks/floor_nodes.py --joints N --roles ROLE[,ROLE...]
        [--trigger timer|state] [--seconds S]
    scripts/in_env python benchmarks/floor_nodes.py --pingpong ping|pong|both [--seconds S]

The floor of :mod:`bench_realtime`: one process per call, with the roles given (the layout of
the run it stands beside), each a bare rclpy node with the same publishers, subscriptions,
types, QoS and rates as the project's node of that name, whose callbacks do nothing but build
the same messages anew and publish them (as ``../shared/tools/rclpy_floor.py`` does for the
lockstep pattern), spun on one EventsExecutor in ``spin_until_future_complete``:

- ``plant``: the actuator and the environment of one process (one plant): a 2 kHz timer
  publishing the actuator's and environment's states and the ground truth; takes commands;
- ``actuator`` / ``environment``: the two apart, coupled over topics (each with its timer);
- ``controller``: takes the state (and the 20 Hz reference) and publishes the command and the
  controller state, on its own 2 kHz timer (``--trigger timer``) or on each state;
- ``reference``: a 20 Hz heartbeat (the Fig. 7 square wave's);
- ``recorder``: raw subscriptions of the recorded topics, nothing written.

One joint uses the mrfob messages; N joints the ros2_control profile (one JointState in, one
Float64MultiArray out, one ControllerStateArray and one SimGroundTruthArray per period, an
environment state per joint). ``--pingpong``: the bare round trip, two nodes in one process
(``both``) or one side per process, a stamped message echoed at 2 kHz; prints JSON with the
round-trip times.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.task import Future

from mrfob_control.interfaces import COMMAND_QOS
from mrfob_control.ros.timing import publisher_qos, set_stamp, state_qos
from mrfob_interfaces.msg import (
    ActuatorState,
    ControllerState,
    ControllerStateArray,
    EnvironmentState,
    SimGroundTruth,
    SimGroundTruthArray,
    TorqueCommand,
    TorqueReference,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

PERIOD = 5e-4  # [s] 2 kHz
OUT, IN = publisher_qos('realtime'), state_qos('realtime')


def _stamped(msg, ns: int):
    set_stamp(msg.header.stamp, ns)
    return msg


class _Role(Node):
    def __init__(self, name: str, joints: list[str], context) -> None:
        super().__init__(f'floor_{name}', context=context)
        self.joints = joints
        self.n = len(joints)

    def topic(self, joint: str, name: str) -> str:
        return name if self.n == 1 else f'{joint}/{name}'


class Plant(_Role):
    """Actuator and environment in one process: one timer, every state published."""

    def __init__(self, joints, context, name='plant', env=True) -> None:
        super().__init__(name, joints, context)
        j = joints
        if self.n == 1:
            self.state = self.create_publisher(ActuatorState, 'actuator_state', OUT)
            self.truth = self.create_publisher(SimGroundTruth, 'sim_ground_truth', OUT)
            self.create_subscription(TorqueCommand, 'tau_m_cmd', lambda m: None, IN)
        else:
            self.state = self.create_publisher(JointState, 'joint_states', OUT)
            self.truth = self.create_publisher(SimGroundTruthArray, 'sim_ground_truth', OUT)
            self.create_subscription(Float64MultiArray, '/effort_controller/commands',
                                     lambda m: None, COMMAND_QOS)
        self.env = [self.create_publisher(EnvironmentState, self.topic(x, 'environment_state'),
                                          OUT) for x in j] if env else []
        self.create_timer(PERIOD, self.tick)

    def tick(self) -> None:
        """Publish the period's messages."""
        ns = time.time_ns()
        if self.n == 1:
            self.state.publish(_stamped(ActuatorState(theta=0.1, tau_e=0.2), ns))
            self.truth.publish(_stamped(SimGroundTruth(tau_frc=0.1), ns))
        else:
            self.state.publish(_stamped(JointState(
                name=self.joints, position=[0.1] * self.n, velocity=[0.0] * self.n,
                effort=[0.2] * self.n), ns))
            self.truth.publish(_stamped(SimGroundTruthArray(
                joint_names=self.joints, tau_frc=[0.1] * self.n, z=[0.0] * self.n,
                e_frc=[0.0] * self.n), ns))
        for pub in self.env:
            pub.publish(_stamped(EnvironmentState(q=0.1, k_e=5.0), ns))


class Actuator(Plant):
    """The actuator apart: its states, and the environment's states taken."""

    def __init__(self, joints, context) -> None:
        super().__init__(joints, context, name='actuator', env=False)
        for x in joints:
            self.create_subscription(EnvironmentState, self.topic(x, 'environment_state'),
                                     lambda m: None, IN)
        # Apart, with several joints each joint's state is the environment's coupling.
        self._apart = [self.create_publisher(ActuatorState, self.topic(x, 'actuator_state'),
                                             OUT) for x in joints] if self.n > 1 else []

    def tick(self) -> None:
        """Publish the period's messages."""
        super().tick()
        ns = time.time_ns()
        for pub in self._apart:
            pub.publish(_stamped(ActuatorState(theta=0.1), ns))


class Environment(_Role):
    """The environment apart: takes the actuator's states, publishes its own on a timer."""

    def __init__(self, joints, context) -> None:
        super().__init__('environment', joints, context)
        for x in joints:
            self.create_subscription(ActuatorState, self.topic(x, 'actuator_state'),
                                     lambda m: None, IN)
        self.env = [self.create_publisher(EnvironmentState, self.topic(x, 'environment_state'),
                                          OUT) for x in joints]
        self.create_timer(PERIOD, self.tick)

    def tick(self) -> None:
        """Publish the period's messages."""
        ns = time.time_ns()
        for pub in self.env:
            pub.publish(_stamped(EnvironmentState(q=0.1, k_e=5.0), ns))


class Controller(_Role):
    """Takes the state, publishes command and controller state (timer or on each state)."""

    def __init__(self, joints, context, trigger: str) -> None:
        super().__init__('controller', joints, context)
        tick = (lambda m: self.tick()) if trigger == 'state' else (lambda m: None)
        if self.n == 1:
            self.create_subscription(ActuatorState, 'actuator_state', tick, IN)
            self.create_subscription(TorqueReference, 'tau_ref', lambda m: None, IN)
            self.cmd = self.create_publisher(TorqueCommand, 'tau_m_cmd', OUT)
            self.out = self.create_publisher(ControllerState, 'controller_state', OUT)
        else:
            self.create_subscription(JointState, 'joint_states', tick, IN)
            self.create_subscription(Float64MultiArray, 'controller/reference', lambda m: None,
                                     IN)
            self.cmd = self.create_publisher(Float64MultiArray, '/effort_controller/commands',
                                             COMMAND_QOS)
            self.out = self.create_publisher(ControllerStateArray, 'controller_state', OUT)
        if trigger == 'timer':
            self.create_timer(PERIOD, self.tick)

    def tick(self) -> None:
        """Publish the tick's messages."""
        ns = time.time_ns()
        if self.n == 1:
            self.cmd.publish(_stamped(TorqueCommand(tau_m=0.1), ns))
            self.out.publish(_stamped(ControllerState(tau_ref=0.6, mode='mrfob'), ns))
        else:
            self.cmd.publish(Float64MultiArray(data=[0.1] * self.n))
            self.out.publish(_stamped(ControllerStateArray(
                joint_names=self.joints, tau_ref=[0.6] * self.n, tau_e=[0.2] * self.n,
                tau_err=[0.4] * self.n, u=[0.1] * self.n, tau_frc_hat=[0.0] * self.n,
                tau_m=[0.1] * self.n, theta_dot=[0.0] * self.n, mode=['mrfob'] * self.n,
                j_r=[0.154] * self.n, f_r=[0.26] * self.n, omega_q=[125.7] * self.n,
                stale_input=[False] * self.n, saturated=[False] * self.n,
                environment_lost=[False] * self.n, fault=[''] * self.n), ns))


class Reference(_Role):
    """A 20 Hz heartbeat."""

    def __init__(self, joints, context) -> None:
        super().__init__('reference', joints, context)
        self.pub = self.create_publisher(
            TorqueReference if self.n == 1 else Float64MultiArray,
            'tau_ref' if self.n == 1 else 'controller/reference', OUT)
        self.create_timer(0.05, self.tick)

    def tick(self) -> None:
        """Publish the heartbeat."""
        if self.n == 1:
            self.pub.publish(_stamped(TorqueReference(tau_ref=0.6), time.time_ns()))
        else:
            self.pub.publish(Float64MultiArray(data=[0.6] * self.n))


class Recorder(_Role):
    """Raw subscriptions of what the recorder records; nothing written."""

    def __init__(self, joints, context) -> None:
        super().__init__('recorder', joints, context)
        rec = state_qos('realtime', 4000)
        topics = [(EnvironmentState, self.topic(x, 'environment_state')) for x in joints]
        if self.n == 1:
            topics += [(ActuatorState, 'actuator_state'), (SimGroundTruth, 'sim_ground_truth'),
                       (TorqueCommand, 'tau_m_cmd'), (ControllerState, 'controller_state'),
                       (TorqueReference, 'tau_ref')]
        else:
            topics += [(JointState, 'joint_states'), (SimGroundTruthArray, 'sim_ground_truth'),
                       (ControllerStateArray, 'controller_state')]
        self.count = 0
        for cls, name in topics:
            self.create_subscription(cls, name, self._take, rec, raw=True)

    def _take(self, _data) -> None:
        self.count += 1


ROLES = {'plant': Plant, 'actuator': Actuator, 'environment': Environment,
         'controller': Controller, 'reference': Reference, 'recorder': Recorder}


def _spin(nodes, context, seconds: float) -> None:
    executor = EventsExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    done = Future()
    nodes[0].create_timer(seconds, lambda: done.done() or done.set_result(True))
    executor.spin_until_future_complete(done, timeout_sec=seconds + 30)
    executor.shutdown()


def run_roles(roles: list[str], joints: int, trigger: str, seconds: float) -> None:
    """Build the roles in one process and spin them ``seconds``."""
    context = rclpy.Context()
    rclpy.init(context=context)
    names = ['joint1'] if joints == 1 else [f'joint{i + 1}' for i in range(joints)]
    nodes = [ROLES[r](names, context, trigger) if r == 'controller' else
             ROLES[r](names, context) for r in roles]
    _spin(nodes, context, seconds)
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown(context=context)


def pingpong(side: str, seconds: float) -> None:
    """Round trips of a 2 kHz stamped message (``both``: ping and pong in this process)."""
    context = rclpy.Context()
    rclpy.init(context=context)
    nodes, rtts = [], []
    if side in ('pong', 'both'):
        pong = Node('floor_pong', context=context)
        echo = pong.create_publisher(TorqueCommand, 'floor_pong', IN)
        pong.create_subscription(TorqueCommand, 'floor_ping', echo.publish, IN)
        nodes.append(pong)
    if side in ('ping', 'both'):
        ping = Node('floor_ping', context=context)
        out = ping.create_publisher(TorqueCommand, 'floor_ping', IN)
        t0 = time.monotonic() + 2.0  # discovery and warm-up
        ping.create_subscription(
            TorqueCommand, 'floor_pong',
            lambda m: time.monotonic() > t0 and rtts.append(
                time.time_ns() - m.header.stamp.sec * 1_000_000_000 - m.header.stamp.nanosec),
            IN)
        ping.create_timer(PERIOD, lambda: out.publish(_stamped(TorqueCommand(),
                                                               time.time_ns())))
        nodes.append(ping)
    _spin(nodes, context, seconds)
    if side != 'pong':
        print(json.dumps({'rtt_ns': rtts}), flush=True)
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown(context=context)


def main(argv=None) -> int:
    """Command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--joints', type=int, default=1)
    p.add_argument('--roles', default='plant,controller,reference,recorder')
    p.add_argument('--trigger', choices=('timer', 'state'), default='timer')
    p.add_argument('--pingpong', choices=('ping', 'pong', 'both'), default=None)
    p.add_argument('--seconds', type=float, default=20.0)
    args = p.parse_args(argv)
    if args.pingpong:
        pingpong(args.pingpong, args.seconds)
    else:
        run_roles(args.roles.split(','), args.joints, args.trigger, args.seconds)
    return 0


if __name__ == '__main__':
    sys.exit(main())
