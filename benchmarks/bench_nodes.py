"""Speed of the ROS nodes in lockstep at 2 kHz, against rclpy's own floor: prints figures.

    scripts/in_env python benchmarks/bench_nodes.py [--quick] [--repeats N] [--json PATH]

Lockstep: the actuator steps when the controller has answered, as fast as the messages go;
the real-time factor RTF = simulated time / wall time says what a period costs. Scenario
Fig. 7 (``mrfob_tools/config/scenarios/fig7.yaml``), controller 3 (PD + MR-FOB, f_r = f_m),
2 kHz, node parameters from :func:`mrfob_tools.stack.node_parameters`. Set-ups, each run
``--repeats`` times in turn (so that a slow minute of this shared machine hits all of them):

- ``rclpy floor``: what rclpy itself costs for the pattern (:func:`_floor_nodes`): four bare
  nodes in one process on one EventsExecutor, 7 messages per period on the same topics with
  the same types and QoS, callbacks that only republish;
- ``composed``: :func:`mrfob_tools.stack.run_stack` -- the four nodes in one process on one
  EventsExecutor, the actuator and environment integrating one plant (``collect=False``);
- ``composed + probe``: the same with the collecting probe node (``collect=True``, what
  ``make experiment``'s runs add);
- ``processes``: ``ros2 run`` of each node (the mission's shape; a ``/clock`` reader here
  times it: slightly pessimistic).

In one process the wall time runs from the actuator's first to its last state publication
(:func:`_timed_plant`), so construction, discovery and start-up are excluded. The composed
set-ups are printed as a fraction of the floor's RTF (issue 25's goal >= 0.9). Real time is
``benchmarks/bench_realtime.py``'s.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import shutil
import sys
import tempfile
import time

import numpy as np
import yaml

from mrfob_tools.processes import start_group, stop_groups

RATE_HZ = 2000.0
PERIOD_NS = 500_000
SCENARIO, CONTROLLER = 'fig7', 3
FLOOR = 'rclpy floor'
FLOOR_GOAL = 0.9  # issue 25: the composed stack's RTF over the floor's
_NODES = (('mrfob_control', 'controller'), ('mrfob_control', 'reference'),
          ('mrfob_sim', 'environment'), ('mrfob_sim', 'actuator'))  # actuator (starts) last


def _load():
    from mrfob_tools.offline.scenario import load_scenario

    scenario = load_scenario(SCENARIO)
    return scenario, scenario.controllers[CONTROLLER]


def _new_context():
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    return context


def _spin(executor, until, wall_limit: float) -> None:
    end = time.monotonic() + wall_limit
    while executor.context.ok() and not until() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def _rtf(first: tuple | None, last: tuple | None) -> dict:
    """RTF from (wall time [s], step) at the first and the last state publication."""
    if first is None or last is None or last[1] <= first[1]:
        return {'rtf': 0.0, 'us_per_period': math.nan}
    steps, wall = last[1] - first[1], last[0] - first[0]
    return {'rtf': steps * PERIOD_NS * 1e-9 / wall, 'us_per_period': wall / steps * 1e6}


class _timed_plant:  # noqa: N801 (a context manager used like a function)
    """Record (perf_counter, step) at every lockstep state publication of the real actuator."""

    def __enter__(self):
        from mrfob_sim.plant_timing import LockstepPlant

        self.cls, self.original = LockstepPlant, LockstepPlant._publish
        self.first = self.last = None
        original, outer = self.original, self

        def publish(plant) -> None:
            original(plant)
            mark = (time.perf_counter(), plant.step)
            if outer.first is None:
                outer.first = mark
            outer.last = mark

        LockstepPlant._publish = publish
        return self

    def __exit__(self, *exc) -> None:
        self.cls._publish = self.original


def composed(sc, spec, seconds: float, collect: bool) -> dict:
    """Run the four nodes in one process (:func:`mrfob_tools.stack.run_stack`); RTF."""
    from mrfob_tools.stack import run_stack

    with _timed_plant() as timed:
        run_stack(sc, spec, timing='lockstep', duration=seconds, collect=collect,
                  timeout=10 * seconds + 30)
    return _rtf(timed.first, timed.last)


def processes(sc, spec, seconds: float, wall_limit: float, workdir: Path) -> dict:
    """``ros2 run`` of each node; RTF from the /clock stamps over their arrival times here."""
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from mrfob_control.ros.timing import ns_from_stamp
    from mrfob_tools.stack import node_parameters

    ros2 = shutil.which('ros2')
    if ros2 is None:
        msg = 'ros2 not on PATH: run through scripts/in_env'
        raise RuntimeError(msg)
    params = node_parameters(sc, spec, timing='lockstep', duration=seconds)
    files = {}
    for _, name in _NODES:
        files[name] = workdir / f'{name}.yaml'
        files[name].write_text(yaml.safe_dump({name: {'ros__parameters': params[name]}}))
    context = _new_context()
    node = Node('bench_clock_listener', context=context)
    arrivals = []  # (arrival [s], stamp [ns])
    node.create_subscription(
        Clock, '/clock', lambda m: arrivals.append((time.perf_counter(), ns_from_stamp(m.clock))),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    end_ns = round(seconds * 1e9) - PERIOD_NS // 2
    procs = []
    try:
        env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
        for package, name in _NODES:
            procs.append(start_group([ros2, 'run', package, name, '--ros-args',
                                      '--params-file', str(files[name])],
                                     log=workdir / f'{name}.log', env=env))
        _spin(executor, lambda: bool(arrivals), 60.0)  # start-up: not timed
        _spin(executor, lambda: arrivals[-1][1] >= end_ns, wall_limit)
    finally:
        stop_groups(procs, grace=5.0)
        node.destroy_node()
        executor.shutdown()
        context.try_shutdown()
    if len(arrivals) < 2:
        return {'rtf': 0.0, 'us_per_period': math.nan, 'error': 'no /clock received'}
    last = max(range(len(arrivals)), key=lambda i: arrivals[i][1])
    first = (arrivals[0][0], arrivals[0][1] // PERIOD_NS)
    return _rtf(first, (arrivals[last][0], arrivals[last][1] // PERIOD_NS))


def _floor_nodes(context, n_periods: int) -> list:
    """Build the lockstep stack's message pattern with callbacks that only republish (floor).

    Per period k, as the nodes do it (topics, message types and QoS of
    :mod:`mrfob_control.ros.timing`'s lockstep profile): the actuator publishes
    ``actuator_state`` k and ``/clock`` k; the environment answers ``actuator_state`` k with
    ``environment_state`` k+1; the reference answers ``/clock`` k with ``tau_ref`` k; the
    controller, once it has ``/clock``, ``actuator_state`` and ``tau_ref`` of step k, publishes
    ``tau_m_cmd`` k and ``controller_state`` k; the actuator, once it has ``tau_m_cmd`` k and
    ``environment_state`` k+1, publishes ``sim_ground_truth`` k and starts period k+1: 7
    messages per period. No physics, no control law, no bookkeeping: preallocated messages,
    a stamp set, a publish. The actuator records ``time.perf_counter()`` at its first and
    last ``actuator_state``, as :func:`_timed_plant` does for the real one.
    """
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from mrfob_control.ros.timing import ns_from_stamp, publisher_qos, set_stamp, state_qos
    from mrfob_interfaces.msg import (
        ActuatorState,
        ControllerState,
        EnvironmentState,
        SimGroundTruth,
        TorqueCommand,
        TorqueReference,
    )

    sub_qos, pub_qos = state_qos('lockstep'), publisher_qos('lockstep')

    def step(stamp) -> int:
        return ns_from_stamp(stamp) // PERIOD_NS

    class Actuator(Node):
        def __init__(self):
            super().__init__('floor_actuator', context=context)
            self.state_pub = self.create_publisher(ActuatorState, 'actuator_state', pub_qos)
            self.truth_pub = self.create_publisher(SimGroundTruth, 'sim_ground_truth', pub_qos)
            self.clock_pub = self.create_publisher(Clock, '/clock', sub_qos)
            self.create_subscription(TorqueCommand, 'tau_m_cmd', self._on_cmd, sub_qos)
            self.create_subscription(EnvironmentState, 'environment_state', self._on_env,
                                     sub_qos)
            self.state, self.truth, self.clock = ActuatorState(), SimGroundTruth(), Clock()
            self.step, self.cmd, self.env = 0, -1, -1
            self.t_first = self.t_last = None
            self.k_first = self.k_last = 0
            self.period = PERIOD_NS * 1e-9
            self.finished = False

        def publish_state(self):
            ns = self.step * PERIOD_NS
            set_stamp(self.state.header.stamp, ns)
            set_stamp(self.clock.clock, ns)
            self.state_pub.publish(self.state)
            self.clock_pub.publish(self.clock)
            now = time.perf_counter()
            if self.t_first is None:
                self.t_first, self.k_first = now, self.step
            self.t_last, self.k_last = now, self.step

        def _on_cmd(self, m):
            self.cmd = step(m.header.stamp)
            self._advance()

        def _on_env(self, m):
            self.env = step(m.header.stamp)
            self._advance()

        def _advance(self):
            if self.cmd == self.step and self.env == self.step + 1 and not self.finished:
                set_stamp(self.truth.header.stamp, self.step * PERIOD_NS)
                self.truth_pub.publish(self.truth)
                self.step += 1
                self.publish_state()
                self.finished = self.step >= n_periods

    class Environment(Node):
        def __init__(self):
            super().__init__('floor_environment', context=context)
            self.pub = self.create_publisher(EnvironmentState, 'environment_state', pub_qos)
            self.create_subscription(ActuatorState, 'actuator_state', self._on_state, sub_qos)
            self.msg = EnvironmentState()

        def _on_state(self, m):
            set_stamp(self.msg.header.stamp, (step(m.header.stamp) + 1) * PERIOD_NS)
            self.pub.publish(self.msg)

    class Reference(Node):
        def __init__(self):
            super().__init__('floor_reference', context=context)
            self.pub = self.create_publisher(TorqueReference, 'tau_ref', pub_qos)
            self.create_subscription(Clock, '/clock', self._on_clock, sub_qos)
            self.msg = TorqueReference()

        def _on_clock(self, m):
            set_stamp(self.msg.header.stamp, ns_from_stamp(m.clock))
            self.pub.publish(self.msg)

    class Controller(Node):
        def __init__(self):
            super().__init__('floor_controller', context=context)
            self.cmd_pub = self.create_publisher(TorqueCommand, 'tau_m_cmd', pub_qos)
            self.state_pub = self.create_publisher(ControllerState, 'controller_state', pub_qos)
            self.create_subscription(ActuatorState, 'actuator_state', self._on_state, sub_qos)
            self.create_subscription(TorqueReference, 'tau_ref', self._on_ref, sub_qos)
            self.create_subscription(Clock, '/clock', self._on_clock, sub_qos)
            self.cmd, self.out = TorqueCommand(), ControllerState()
            self.got = {'state': -1, 'ref': -1, 'clock': -1}
            self.done = -1

        def _on_state(self, m):
            self._have('state', step(m.header.stamp))

        def _on_ref(self, m):
            self._have('ref', step(m.header.stamp))

        def _on_clock(self, m):
            self._have('clock', step(m.clock))

        def _have(self, what, k):
            self.got[what] = k
            if k > self.done and all(v == k for v in self.got.values()):
                self.done = k
                ns = k * PERIOD_NS
                set_stamp(self.cmd.header.stamp, ns)
                set_stamp(self.out.header.stamp, ns)
                self.cmd_pub.publish(self.cmd)
                self.state_pub.publish(self.out)

    return [Controller(), Reference(), Environment(), Actuator()]


def floor(seconds: float, wall_limit: float) -> dict:
    """Run the rclpy floor of the lockstep pattern (:func:`_floor_nodes`); RTF."""
    from rclpy.experimental import EventsExecutor

    context = _new_context()
    nodes = _floor_nodes(context, round(seconds * RATE_HZ))
    executor = EventsExecutor(context=context)
    try:
        for node in nodes:
            executor.add_node(node)
        actuator = nodes[-1]
        # Start once every reader is matched, as the real actuator waits for its subscribers.
        pubs = [actuator.state_pub, actuator.clock_pub, nodes[0].cmd_pub, nodes[1].pub,
                nodes[2].pub]
        _spin(executor, lambda: all(p.get_subscription_count() for p in pubs), 30.0)
        actuator.publish_state()
        _spin(executor, lambda: actuator.finished, wall_limit)
        return _rtf((actuator.t_first, actuator.k_first), (actuator.t_last, actuator.k_last))
    finally:
        for node in nodes:
            node.destroy_node()
        executor.shutdown()
        context.try_shutdown()


def _range(values) -> str:
    v = [x for x in values if math.isfinite(x) and x > 0]
    return f'{np.median(v):.2f} [{min(v):.2f}, {max(v):.2f}]' if v else 'n/a'


def main(argv=None) -> int:
    """Run every set-up ``--repeats`` times in turn; print RTF and the ratio to the floor."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='1 s simulated, one repeat')
    parser.add_argument('--repeats', type=int, help='runs per set-up (default 3; quick 1)')
    parser.add_argument('--seconds', type=float, help='simulated time per run [s] (default 4)')
    parser.add_argument('--wall-cap', type=float, default=30.0,
                        help='wall-time cap of a run [s]')
    parser.add_argument('--no-processes', action='store_true',
                        help='leave out the ros2 run set-up')
    parser.add_argument('--json', type=Path, help='also write the figures to this JSON file')
    args = parser.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 3)
    seconds = args.seconds or (1.0 if args.quick else 4.0)
    sc, spec = _load()
    with tempfile.TemporaryDirectory(prefix='bench_nodes_') as tmp:
        setups = {
            FLOOR: lambda: floor(seconds, args.wall_cap),
            'composed': lambda: composed(sc, spec, seconds, collect=False),
            'composed + probe': lambda: composed(sc, spec, seconds, collect=True),
        }
        if not args.no_processes:
            setups['processes'] = lambda: processes(sc, spec, seconds, args.wall_cap, Path(tmp))
        load = ', '.join(f'{x:.2f}' for x in os.getloadavg())
        print(f'lockstep, {SCENARIO} controller {CONTROLLER}, 2 kHz, {seconds:g} s simulated, '
              f'{repeats} repeat(s), {os.cpu_count()} CPUs, load average {load}')
        runs = {name: [] for name in setups}
        for _ in range(repeats):
            for name, run in setups.items():
                try:
                    runs[name].append(run())
                except Exception as exc:  # noqa: BLE001 (one failed set-up; the rest run)
                    runs[name].append({'rtf': 0.0, 'us_per_period': math.nan,
                                       'error': f'{type(exc).__name__}: {exc}'})
    floor_rtf = float(np.median([r['rtf'] for r in runs[FLOOR]]))
    print(f"{'set-up':18s} {'RTF median [min, max]':24s} {'us/period':>9s} {'of floor':>8s}")
    figures = {'scenario': SCENARIO, 'controller': CONTROLLER, 'seconds': seconds,
               'repeats': repeats, 'floor_goal': FLOOR_GOAL, 'setups': runs}
    for name, rs in runs.items():
        rtf = [r['rtf'] for r in rs]
        ratio = float(np.median(rtf)) / floor_rtf if floor_rtf > 0 else math.nan
        errors = '; '.join(r['error'] for r in rs if 'error' in r)
        print(f"{name:18s} {_range(rtf):24s} "
              f"{np.nanmedian([r['us_per_period'] for r in rs]):9.0f} {ratio:8.2f}"
              + (f'  ({errors})' if errors else ''))
        figures[name] = {'rtf_median': float(np.median(rtf)), 'rtf_min': min(rtf),
                         'rtf_max': max(rtf), 'of_floor': ratio, 'us_per_period_median':
                         float(np.nanmedian([r['us_per_period'] for r in rs])),
                         'errors': [r['error'] for r in rs if 'error' in r]}
    ratio = figures['composed']['of_floor']
    print(f"composed: {ratio:.2f} of the floor's RTF (goal >= {FLOOR_GOAL:g}: "
          f"{'met' if ratio >= FLOOR_GOAL else 'not met'})")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
