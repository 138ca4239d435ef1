"""Speed of the ROS nodes at 2 kHz: prints figures, never asserts.

Run from the repository root (own ROS domain, the machine's load is not controlled):
    export ROS_DOMAIN_ID=87 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    scripts/in_env python benchmarks/bench_nodes.py [--quick] [--json PATH]

Scenario: Fig. 7 (``mrfob_tools/config/scenarios/fig7.yaml``), controller 3 (PD + MR-FOB,
f_r = f_m), control rate 2 kHz; node parameters from :func:`mrfob_tools.stack.node_parameters`.

Lockstep (simulation time; real-time factor RTF = simulated time / wall time):

- ``events run_stack``: :func:`mrfob_tools.stack.run_stack` (one process, one EventsExecutor
  driven by ``spin_once``), with ``collect=False`` and ``collect=True``.
- ``single`` / ``multi``: the same four nodes built here (``node_parameters`` as
  ``Parameter`` overrides, one Context) on a SingleThreadedExecutor / MultiThreadedExecutor
  (default thread count), driven by ``spin_once`` in a loop.
- ``processes``: ``ros2 run`` of each node (EventsExecutor of ``run_node``), parameters passed
  as ``-p name:=value``.
- ``rclpy floor``: what rclpy itself costs for that message pattern (:func:`_floor_nodes`):
  four bare nodes in one process on one EventsExecutor driven by ``spin_once``, the same 7
  messages per period on the same topics with the same types and QoS, callbacks that only
  republish. The run_stack set-ups are printed as a fraction of its RTF (goal >= 0.9): what
  is left to gain in the nodes' own Python, as opposed to rclpy's.

In one process the wall time is taken from the actuator's first to its last state publication
(a subclass of ActuatorNode that records ``time.perf_counter()`` in ``_publish_state``; for
``run_stack`` the module attribute is swapped for the run), so node construction, discovery
and start-up are excluded. For processes a best-effort ``/clock`` reader in this process
records arrival times; RTF is the stamp advance over the arrival-time span (one more reader
of ``/clock``: slightly pessimistic). A run stops at the simulated duration or at a wall-time
cap; the RTF is then taken over the part that ran.

Real time (wall-clock timers, best-effort depth-1 state topics):

- ``events run_stack``: ``run_stack(timing='realtime', collect=False)`` plus a probe node
  added with ``extra_nodes`` (same EventsExecutor).
- ``single`` / ``multi``: the four nodes plus the probe built here on that executor.
- ``processes, trigger=timer|state``: the four nodes as ``ros2 run`` processes, the probe in
  this process; the controller's ``trigger`` as named.
- ``FIFO 50, pinned, trigger=...``: the same with ``sched_priority:=50`` on every node, the
  controller alone on CPU 1 and the other three on CPU 0 (``_pinned``).
- platform ceiling: a bare Python 2 kHz absolute-deadline sleep loop (no ROS), default and
  SCHED_FIFO; the C equivalent is ``benchmarks/cyclic.c`` (docs/realtime.md).
- ``ping-pong``: two bare rclpy processes (this script in hidden roles, EventsExecutor via
  ``spin_once``): one publishes a stamped ``TorqueCommand`` from a 2 kHz wall timer, the other
  echoes it (best effort, depth 1); one-way = round trip / 2. Run in the same invocation,
  before the real-time set-ups (not at the same time, so that they do not load each other).
  The ping side's timer doubles as a bare-timer reference: the fraction of 2 kHz periods a
  lone rclpy wall timer (one node, nothing else in the process) actually ran. Run twice:
  default scheduling, and SCHED_FIFO with ping on CPU 0 and pong on CPU 1 (the reference of
  the pinned set-ups).

The probe subscribes ``actuator_state``, ``controller_state`` and ``tau_m_cmd`` (best effort,
reader depth 100) and records each message with its receipt time (``time.time_ns()``, the
same CLOCK_REALTIME the nodes stamp with). After a warm-up, over a window of the requested
length measured on the controller_state stamps:

- ticks: controller ticks run (``tick`` counter advance) / (2 kHz x window);
  received: controller_state messages the probe got / the same expected number;
  0 N m: actuator states (of those the probe got) flagged ``environment_lost`` or
  ``command_timeout``, i.e. periods run at zero torque, not in closed loop: a set-up is only
  as fast as its loop is whole.
- period p50/p99: differences of consecutive controller_state header stamps (the node's
  clock) where ``tick`` advanced by one; |dev| p99 = p99 of |period - 0.5 ms|.
- loop latency (the figure compared with the bare round trip, target <= 1.5x): the
  actuator's in-band ``ActuatorState.loop_latency`` (command arrival - stamp of the state it
  was computed from), independent of when the probe runs.
- probe-side latency: each controller_state is matched to the actuator_state it used
  (exact equality of tau_e and theta_dot, the newest such state stamped before the tick);
  the TorqueCommand of that tick has the same stamp. ``lat probe`` = receipt of the command
  - receipt of the state, both at the probe (the two probe hops cancel to first order; wrong
  when the FIFO nodes starve the probe); ``lat stamp`` = command
  receipt - state header stamp (adds the actuator's publish and one hop); ``wait`` =
  controller tick stamp - state stamp (delivery plus the wait for the controller's own timer,
  whose phase to the actuator's timer is arbitrary: up to one period). ``reused`` = ticks
  that used a state an earlier tick had already used (no fresh state in between).

Caveats: 2 cores, other people's jobs running (load not controlled, printed ``os.getloadavg``
before each section); medians and [min, max] over ``--repeats`` runs. In-process probes run on
the measured executor and add work to it. Python GC and numba dispatch are left as in the
nodes. The matching of command to state relies on the values being copied exactly (they are:
float64 fields passed through).
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from mrfob_tools.processes import start_group, stop_groups

RATE_HZ = 2000.0
PERIOD_NS = 500_000
FIFO_PRIORITY = 50  # the pinned set-ups' SCHED_FIFO priority (mrfob_control.ros.scheduling)
SCENARIO, CONTROLLER = 'fig7', 3
FLOOR = 'rclpy floor (republish only)'  # the lockstep set-up the stack is compared with
FLOOR_GOAL = 0.9  # the stack's RTF as a fraction of the floor's that counts as close to it
_NODES = (('mrfob_control', 'controller'), ('mrfob_control', 'reference'),
          ('mrfob_sim', 'environment'), ('mrfob_sim', 'actuator'))  # actuator (starts) last


# ------------------------------------------------------------------------- helpers
def _load():
    from mrfob_tools.offline.scenario import load_scenario

    scenario = load_scenario(SCENARIO)
    return scenario, scenario.controllers[CONTROLLER]


def _arg(value) -> str:
    """One ``-p name:=value`` value in the YAML form rcl parses."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return text if '.' in text else f'{value:.17e}'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_arg(v) for v in value) + ']'
    return str(value)


def _ros_args(params: dict) -> list[str]:
    args = ['--ros-args']
    for name, value in params.items():
        args += ['-p', f'{name}:={_arg(value)}']
    return args


def _spawn(cmd: list[str], log: Path) -> subprocess.Popen:
    return start_group(cmd, log=log, env={**os.environ, 'PYTHONUNBUFFERED': '1'})


def _spawn_stack(params: dict, workdir: Path) -> list[subprocess.Popen]:
    ros2 = shutil.which('ros2')
    if ros2 is None:
        msg = 'ros2 not on PATH: run through scripts/in_env'
        raise RuntimeError(msg)
    procs = []
    try:
        for package, name in _NODES:
            if name == 'actuator':
                time.sleep(0.5)  # let the others come up first (the actuator re-sends anyway)
            procs.append(_spawn([ros2, 'run', package, name, *_ros_args(params[name])],
                                workdir / f'{name}.log'))
    except BaseException:
        stop_groups(procs, grace=5.0)
        raise
    return procs


def _executor(kind: str, context):
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    return {'events': EventsExecutor, 'single': SingleThreadedExecutor,
            'multi': MultiThreadedExecutor}[kind](context=context)


def _timed_actuator():
    """ActuatorNode subclass recording the wall time of its first and last state publication."""
    from mrfob_sim.actuator_node import ActuatorNode

    class TimedActuator(ActuatorNode):
        instances: list = []

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.t_first = self.t_last = None
            self.k_first = self.k_last = 0
            TimedActuator.instances.append(self)

        def _publish_state(self):
            super()._publish_state()
            now = time.perf_counter()
            if self.t_first is None:
                self.t_first, self.k_first = now, self.step
            self.t_last, self.k_last = now, self.step

    return TimedActuator


def _actuator_rtf(actuator) -> dict:
    if actuator.t_first is None or actuator.k_last <= actuator.k_first:
        return {'rtf': 0.0, 'sim_s': 0.0, 'wall_s': 0.0}
    sim = (actuator.k_last - actuator.k_first) * actuator.period
    wall = actuator.t_last - actuator.t_first
    return {'rtf': sim / wall, 'sim_s': sim, 'wall_s': wall}


def _build_nodes(params: dict, context, actuator_cls=None) -> list:
    from rclpy.parameter import Parameter

    from mrfob_control.controller_node import ControllerNode
    from mrfob_control.reference_node import ReferenceNode
    from mrfob_sim.actuator_node import ActuatorNode
    from mrfob_sim.environment_node import EnvironmentNode

    classes = {'controller': ControllerNode, 'reference': ReferenceNode,
               'environment': EnvironmentNode, 'actuator': actuator_cls or ActuatorNode}
    nodes = []
    try:
        for _, name in _NODES:
            overrides = [Parameter(k, value=v) for k, v in params[name].items()]
            nodes.append(classes[name](context=context, parameter_overrides=overrides))
    except BaseException:
        for node in nodes:
            node.destroy_node()
        raise
    return nodes


def _spin(executor, until, wall_limit: float) -> None:
    end = time.monotonic() + wall_limit
    while executor.context.ok() and not until() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def _new_context():
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    return context


def _close(nodes, executor, context) -> None:
    import rclpy

    for node in nodes:
        if executor is not None:
            executor.remove_node(node)
        node.destroy_node()
    if executor is not None:
        executor.shutdown()
    rclpy.try_shutdown(context=context)


def _summary(values) -> dict:
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return {'median': float('nan'), 'min': float('nan'), 'max': float('nan')}
    return {'median': float(np.median(v)), 'min': float(min(v)), 'max': float(max(v))}


# ------------------------------------------------------------------------- lockstep
def lockstep_run_stack(sc, spec, seconds: float, collect: bool) -> dict:
    import mrfob_sim.actuator_node as actuator_module
    from mrfob_tools.stack import run_stack

    timed = _timed_actuator()
    original = actuator_module.ActuatorNode
    actuator_module.ActuatorNode = timed
    try:
        result = run_stack(sc, spec, timing='lockstep', duration=seconds, collect=collect,
                           timeout=10 * seconds + 30)
    finally:
        actuator_module.ActuatorNode = original
    out = _actuator_rtf(timed.instances[-1])
    if result is not None:
        out['rtf_run_stack'] = result.real_time_factor  # its own figure (incl. start-up)
        out['ticks'] = len(result.t)
    return out


def lockstep_inproc(sc, spec, seconds: float, kind: str, wall_limit: float) -> dict:
    from mrfob_tools.stack import node_parameters

    params = node_parameters(sc, spec, timing='lockstep', duration=seconds)
    context = _new_context()
    nodes, executor = [], None
    try:
        timed = _timed_actuator()
        nodes = _build_nodes(params, context, timed)
        executor = _executor(kind, context)
        for node in nodes:
            executor.add_node(node)
        actuator = nodes[-1]
        _spin(executor, lambda: actuator.finished, wall_limit)
        out = _actuator_rtf(actuator)
        out['finished'] = actuator.finished
        return out
    finally:
        _close(nodes, executor, context)


def lockstep_processes(sc, spec, seconds: float, wall_limit: float, workdir: Path) -> dict:
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from mrfob_control.ros.timing import ns_from_stamp
    from mrfob_tools.stack import node_parameters

    params = node_parameters(sc, spec, timing='lockstep', duration=seconds)
    context = _new_context()
    node = Node('bench_clock_listener', context=context)
    arrivals = []  # (stamp [ns], arrival [s])
    node.create_subscription(
        Clock, '/clock', lambda m: arrivals.append((ns_from_stamp(m.clock), time.perf_counter())),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor = _executor('events', context)
    executor.add_node(node)
    end_ns = round(seconds * 1e9) - PERIOD_NS // 2
    procs = []
    try:
        procs = _spawn_stack(params, workdir)
        _spin(executor, lambda: bool(arrivals), 60.0)  # start-up: not timed
        _spin(executor, lambda: arrivals[-1][0] >= end_ns, wall_limit)
    finally:
        stop_groups(procs, grace=5.0)
        _close([node], executor, context)
    if len(arrivals) < 2:
        return {'rtf': 0.0, 'sim_s': 0.0, 'wall_s': 0.0, 'error': 'no /clock received'}
    stamps = np.array([a[0] for a in arrivals])
    times = np.array([a[1] for a in arrivals])
    last = int(np.argmax(stamps))
    sim = (stamps[last] - stamps[0]) * 1e-9
    wall = times[last] - times[0]
    return {'rtf': sim / wall if wall > 0 else 0.0, 'sim_s': float(sim), 'wall_s': float(wall),
            'finished': bool(stamps[last] >= end_ns)}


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
    last ``actuator_state``, as :func:`_timed_actuator` does for the real one.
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


def lockstep_floor(seconds: float, wall_limit: float) -> dict:
    """Run the rclpy floor of the lockstep pattern (:func:`_floor_nodes`, EventsExecutor)."""
    n_periods = round(seconds * RATE_HZ)
    context = _new_context()
    nodes, executor = [], None
    try:
        nodes = _floor_nodes(context, n_periods)
        executor = _executor('events', context)
        for node in nodes:
            executor.add_node(node)
        actuator = nodes[-1]
        # Start once every reader is matched, as the real actuator waits for its subscribers.
        pubs = [actuator.state_pub, actuator.clock_pub, nodes[0].cmd_pub, nodes[1].pub,
                nodes[2].pub]
        _spin(executor, lambda: all(p.get_subscription_count() for p in pubs), 30.0)
        actuator.publish_state()
        _spin(executor, lambda: actuator.finished, wall_limit)
        out = _actuator_rtf(actuator)
        out['finished'] = actuator.finished
        if out['sim_s'] > 0:
            out['us_per_period'] = out['wall_s'] / (actuator.k_last - actuator.k_first) * 1e6
        return out
    finally:
        _close(nodes, executor, context)


# ------------------------------------------------------------------------- real time
def _make_probe(context):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mrfob_interfaces.msg import ActuatorState, ControllerState, TorqueCommand
    from mrfob_control.ros.timing import ns_from_stamp

    class Probe(Node):
        def __init__(self):
            super().__init__('bench_probe', context=context)
            self.act, self.ctrl, self.cmd = [], [], []
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
            self.create_subscription(ActuatorState, 'actuator_state', self._on_act, qos)
            self.create_subscription(ControllerState, 'controller_state', self._on_ctrl, qos)
            self.create_subscription(TorqueCommand, 'tau_m_cmd', self._on_cmd, qos)

        def _on_act(self, m):
            self.act.append((ns_from_stamp(m.header.stamp), m.tau_e, m.theta_dot,
                             time.time_ns(), m.loop_latency,
                             m.environment_lost or m.command_timeout))

        def _on_ctrl(self, m):
            self.ctrl.append((ns_from_stamp(m.header.stamp), m.tick, m.tau_e, m.theta_dot,
                              m.stale_input, time.time_ns()))

        def _on_cmd(self, m):
            self.cmd.append((ns_from_stamp(m.header.stamp), time.time_ns()))

    return Probe()


def _pcts(values, scale: float = 1e-6) -> dict:
    if len(values) == 0:
        return {'p50': float('nan'), 'p99': float('nan'), 'n': 0}
    a = np.asarray(values, dtype=float) * scale
    return {'p50': float(np.percentile(a, 50)), 'p99': float(np.percentile(a, 99)),
            'n': int(a.size)}


def realtime_metrics(probe, warmup: float, seconds: float) -> dict:
    """Tick fraction, period and latency figures of a probe's records (see module docstring)."""
    if len(probe.ctrl) < 2:
        return {'error': 'no controller_state received'}
    ctrl = sorted(probe.ctrl)
    t0 = ctrl[0][0] + round(warmup * 1e9)
    t1 = t0 + round(seconds * 1e9)
    win = [r for r in ctrl if t0 <= r[0] < t1]
    if len(win) < 2:
        return {'error': 'window empty'}
    expected = seconds * RATE_HZ
    out = {'ticks_fraction': (win[-1][1] - win[0][1] + 1) / expected,
           'received_fraction': len(win) / expected,
           'stale_fraction': sum(r[4] for r in win) / len(win)}
    periods = [b[0] - a[0] for a, b in zip(win, win[1:], strict=False) if b[1] == a[1] + 1]
    out['period_ms'] = _pcts(periods)
    out['period_dev_p99_ms'] = _pcts(np.abs(np.asarray(periods) - PERIOD_NS))['p99']
    by_key = {}
    for stamp, tau_e, theta_dot, recv, *_ in sorted(probe.act):
        by_key.setdefault((tau_e, theta_dot), []).append((stamp, recv))
    # In-band loop latency (the actuator's own measurement, see ActuatorState.loop_latency):
    # independent of when this probe is scheduled.
    loop = [lat * 1e9 for stamp, _, _, _, lat, _ in probe.act
            if t0 <= stamp < t1 and math.isfinite(lat)]
    # A loop is only as fast as it is whole: states flagged environment_lost or
    # command_timeout ran at zero torque (e.g. a starved environment), not the closed loop.
    act_win = [a for a in probe.act if t0 <= a[0] < t1]
    out['fallback_fraction'] = sum(a[5] for a in act_win) / max(1, len(act_win))
    out['loop_ms'] = _pcts(loop)
    out['loop_fraction'] = len(loop) / max(1, sum(t0 <= a[0] < t1 for a in probe.act))
    cmd = dict(probe.cmd)
    lat_probe, lat_stamp, wait, used, reused, unmatched = [], [], [], set(), 0, 0
    for stamp, _, tau_e, theta_dot, stale, _ in win:
        if stale:
            continue
        states = by_key.get((tau_e, theta_dot))
        i = bisect.bisect_right(states, (stamp, math.inf)) - 1 if states else -1
        if i < 0 or stamp not in cmd:
            unmatched += 1
            continue
        s_stamp, s_recv = states[i]
        if s_stamp in used:
            reused += 1
            continue
        used.add(s_stamp)
        lat_probe.append(cmd[stamp] - s_recv)
        lat_stamp.append(cmd[stamp] - s_stamp)
        wait.append(stamp - s_stamp)
    n = max(1, len(win))
    out.update({'lat_probe_ms': _pcts(lat_probe), 'lat_stamp_ms': _pcts(lat_stamp),
                'wait_ms': _pcts(wait), 'reused_fraction': reused / n,
                'unmatched_fraction': unmatched / n})
    return out


def realtime_run_stack(sc, spec, warmup: float, seconds: float) -> dict:
    from mrfob_tools.stack import run_stack

    probes = []

    def extra(context):
        probes.append(_make_probe(context))
        return probes

    run_stack(sc, spec, timing='realtime', duration=warmup + seconds + 0.2, collect=False,
              extra_nodes=extra)
    return realtime_metrics(probes[0], warmup, seconds)


def realtime_inproc(sc, spec, warmup: float, seconds: float, kind: str) -> dict:
    from mrfob_tools.stack import node_parameters

    params = node_parameters(sc, spec, timing='realtime')
    context = _new_context()
    nodes, executor = [], None
    try:
        probe = _make_probe(context)
        nodes = [probe, *_build_nodes(params, context)]
        executor = _executor(kind, context)
        for node in nodes:
            executor.add_node(node)
        _spin(executor, lambda: False, warmup + seconds + 0.2)
        return realtime_metrics(probe, warmup, seconds)
    finally:
        _close(nodes, executor, context)


def realtime_processes(sc, spec, warmup: float, seconds: float, workdir: Path,
                       extra: dict | None = None) -> dict:
    from mrfob_tools.stack import node_parameters

    params = node_parameters(sc, spec, timing='realtime')
    for name, values in (extra or {}).items():
        params[name].update(values)
    context = _new_context()
    probe = _make_probe(context)
    executor = _executor('events', context)
    executor.add_node(probe)
    procs = []
    try:
        procs = _spawn_stack(params, workdir)
        # Start-up (imports, discovery) until the controller has had states for a while.
        _spin(executor, lambda: any(not r[4] for r in probe.ctrl[-5:]), 60.0)
        probe.act.clear()
        probe.ctrl.clear()
        probe.cmd.clear()
        _spin(executor, lambda: False, warmup + seconds + 0.2)
    finally:
        stop_groups(procs, grace=5.0)
        _close([probe], executor, context)
    return realtime_metrics(probe, warmup, seconds)


# ------------------------------------------------------------------------- ping-pong
def _role_main(role: str, seconds: float, sched: tuple[int, int] | None = None) -> int:
    """Hidden role of this script: ``ping`` (prints JSON) or ``pong`` (echoes until SIGINT)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    from mrfob_interfaces.msg import TorqueCommand
    from mrfob_control.ros.timing import ns_from_stamp, stamp_from_ns, state_qos

    if sched:
        from mrfob_control.ros.scheduling import set_process_scheduling

        set_process_scheduling(sched[0], [sched[1]])
    rclpy.init()
    node = Node(f'bench_{role}')
    qos = state_qos('realtime')
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        if role == 'pong':
            pub = node.create_publisher(TorqueCommand, 'bench_pong', qos)
            node.create_subscription(TorqueCommand, 'bench_ping', pub.publish, qos)
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.05)
            return 0
        pub = node.create_publisher(TorqueCommand, 'bench_ping', qos)
        rtts, sent = [], [0]
        node.create_subscription(
            TorqueCommand, 'bench_pong',
            lambda m: rtts.append(time.time_ns() - ns_from_stamp(m.header.stamp)), qos)
        end = time.monotonic() + 60.0
        while time.monotonic() < end and not (pub.get_subscription_count()
                                              and node.count_publishers('bench_pong')):
            executor.spin_once(timeout_sec=0.05)

        def tick():
            msg = TorqueCommand()
            msg.header.stamp = stamp_from_ns(time.time_ns())
            msg.tau_m = float(sent[0])
            sent[0] += 1
            pub.publish(msg)

        timer = node.create_timer(1.0 / RATE_HZ, tick)
        end = time.monotonic() + 0.5  # warm-up, discarded
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        rtts.clear()
        sent[0] = 0
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        node.destroy_timer(timer)
        end = time.monotonic() + 0.05  # late replies
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        print(json.dumps({'sent': sent[0], 'rtt_ns': rtts}))
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def pingpong(seconds: float, workdir: Path, fifo: bool = False) -> dict:
    """Bare ping-pong; ``fifo``: as the pinned stack (ping on CPU 0, pong on CPU 1, FIFO)."""
    procs = []
    sched = (lambda cpu: ['--_sched', f'{FIFO_PRIORITY},{cpu}']) if fifo else (lambda cpu: [])
    try:
        procs.append(_spawn([sys.executable, __file__, '--_role', 'pong', *sched(1)],
                            workdir / 'pong.log'))
        out = workdir / 'ping.json'
        with open(out, 'w') as fh:
            ping = start_group([sys.executable, __file__, '--_role', 'ping', '--_seconds',
                                str(seconds), *sched(0)], stdout=fh,
                               stderr=subprocess.DEVNULL)  # killed in the finally below
        procs.append(ping)
        ping.wait(timeout=seconds + 90)
        data = json.loads(out.read_text().strip().splitlines()[-1])
    finally:
        stop_groups(procs, grace=5.0)
    rtt = np.asarray(data['rtt_ns'], dtype=float)
    return {'one_way_ms': _pcts(rtt / 2), 'rtt_ms': _pcts(rtt),
            'delivered_fraction': rtt.size / max(1, data['sent']), 'sent': data['sent'],
            'timer_fraction': data['sent'] / (seconds * RATE_HZ)}


# ------------------------------------------------------------------------- driver
def _fmt(s: dict, digits: int = 2) -> str:
    return (f"{s['median']:.{digits}f} [{s['min']:.{digits}f}, {s['max']:.{digits}f}]"
            if math.isfinite(s['median']) else 'n/a')


def _load_line() -> str:
    return 'load average (1/5/15 min): ' + ', '.join(f'{x:.2f}' for x in os.getloadavg())


def run_lockstep(sc, spec, args, workdir: Path) -> dict:
    setups = {
        FLOOR: lambda: lockstep_floor(args.lockstep_seconds, args.wall_cap),
        'events run_stack collect=False': lambda: lockstep_run_stack(
            sc, spec, args.lockstep_seconds, False),
        'events run_stack collect=True': lambda: lockstep_run_stack(
            sc, spec, args.lockstep_seconds, True),
        'single (1 process)': lambda: lockstep_inproc(
            sc, spec, args.lockstep_seconds, 'single', args.wall_cap),
        'multi (1 process)': lambda: lockstep_inproc(
            sc, spec, args.lockstep_seconds, 'multi', min(args.wall_cap, 5.0)),
        'processes (ros2 run, events)': lambda: lockstep_processes(
            sc, spec, args.lockstep_seconds, args.wall_cap, workdir),
    }
    print(f'\nLockstep, {SCENARIO} controller {CONTROLLER}, 2 kHz, '
          f'{args.lockstep_seconds:g} s simulated (cap {args.wall_cap:g} s wall), '
          f'{args.repeats} repeat(s); {_load_line()}')
    results = {name: [] for name in setups}
    for _ in range(args.repeats):
        for name, fn in setups.items():
            try:
                results[name].append(fn())
            except Exception as exc:  # a failed set-up is reported, the others still run
                results[name].append({'error': f'{type(exc).__name__}: {exc}'})
    print(f"{'set-up':32s} {'RTF median [min, max]':24s} {'sim s':>6s} {'wall s':>7s}  >= 1.0")
    summary = {}
    for name, runs in results.items():
        rtf = _summary([r.get('rtf') for r in runs])
        sim = _summary([r.get('sim_s') for r in runs])
        wall = _summary([r.get('wall_s') for r in runs])
        summary[name] = {'rtf': rtf, 'runs': runs}
        errors = '; '.join(r['error'] for r in runs if 'error' in r)
        ok = 'yes' if rtf['median'] >= 1.0 else 'no'
        print(f"{name:32s} {_fmt(rtf):24s} {sim['median']:6.2f} {wall['median']:7.2f}  {ok}"
              + (f'  ({errors})' if errors else ''))
    floor = summary.get(FLOOR, {}).get('rtf', {}).get('median', math.nan)
    if math.isfinite(floor) and floor > 0:
        per_period = _summary([r.get('us_per_period') for r in results[FLOOR]])
        print(f'floor: 4 bare rclpy nodes in one process, EventsExecutor via spin_once, 7 '
              f'messages per 2 kHz period, callbacks that only republish: '
              f'{_fmt(per_period, 0)} us per period, RTF {_fmt(summary[FLOOR]["rtf"])}')
        for name in setups:
            rtf = summary[name]['rtf']['median']
            if name == FLOOR or not name.startswith('events run_stack'):
                continue
            summary[name]['floor_ratio'] = rtf / floor
            print(f'{name}: {rtf / floor:.2f} of the floor (goal >= {FLOOR_GOAL:g}: '
                  f"{'met' if rtf / floor >= FLOOR_GOAL else 'not met'})")
    return summary


def _pinned(trigger: str) -> dict:
    """Return overrides: controller alone on CPU 1, simulation and reference on CPU 0, FIFO.

    One priority for all: the actuator above the environment and reference halves the loop
    latency only by starving the environment (a third of the states then ran at 0 N m,
    flagged; docs/realtime.md), which is no closed loop.
    """
    sim = {'sched_priority': FIFO_PRIORITY, 'cpu_affinity': '0'}
    return {'controller': {'sched_priority': FIFO_PRIORITY, 'cpu_affinity': '1',
                           'trigger': trigger},
            'actuator': sim, 'environment': sim, 'reference': sim}


def _cyclic_main(seconds: float, priority: int) -> int:
    """Hidden role ``cyclic``: a bare Python 2 kHz absolute-deadline loop (no ROS); prints JSON.

    The most a Python thread on this machine can do at 2 kHz: a period counts as missed when
    the loop wakes more than one period late (what rcl's timer does: it skips such periods).
    """
    if priority:
        from mrfob_control.ros.scheduling import set_process_scheduling

        set_process_scheduling(priority, None)
    start = time.monotonic_ns()
    deadline, end, ran = start + PERIOD_NS, start + round(seconds * 1e9), 0
    while deadline < end:
        now = time.monotonic_ns()
        if deadline > now:
            time.sleep((deadline - now) * 1e-9)
        now = time.monotonic_ns()
        ran += 1
        late = (now - deadline) // PERIOD_NS
        deadline += (max(0, late) + 1) * PERIOD_NS
    print(json.dumps({'fraction': ran / (seconds * RATE_HZ)}))
    return 0


def cyclic(seconds: float, fifo: bool) -> dict:
    args = [sys.executable, __file__, '--_role', 'cyclic', '--_seconds', str(seconds)]
    if fifo:
        args += ['--_sched', str(FIFO_PRIORITY)]
    out = subprocess.run(args, capture_output=True, text=True, timeout=seconds + 60, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def run_realtime(sc, spec, args, workdir: Path) -> dict:
    w, n = args.warmup, args.realtime_seconds
    fifo = f'FIFO {FIFO_PRIORITY}, pinned'
    bare_setups = {
        'default': lambda: pingpong(n, workdir),
        fifo: lambda: pingpong(n, workdir, fifo=True),
    }
    # (set-up, its bare reference, run)
    setups = {
        'events run_stack (1 process)': ('default', lambda: realtime_run_stack(sc, spec, w, n)),
        'single (1 process)': ('default', lambda: realtime_inproc(sc, spec, w, n, 'single')),
        'multi (1 process)': ('default', lambda: realtime_inproc(sc, spec, w, n, 'multi')),
        'processes, trigger=timer': ('default', lambda: realtime_processes(
            sc, spec, w, n, workdir, {'controller': {'trigger': 'timer'}})),
        'processes, trigger=state': ('default', lambda: realtime_processes(
            sc, spec, w, n, workdir, {'controller': {'trigger': 'state'}})),
        f'{fifo}, trigger=timer': (fifo, lambda: realtime_processes(
            sc, spec, w, n, workdir, _pinned('timer'))),
        f'{fifo}, trigger=state': (fifo, lambda: realtime_processes(
            sc, spec, w, n, workdir, _pinned('state'))),
    }
    if args.only:
        setups = {k: v for k, v in setups.items() if args.only in k}
    print(f'\nReal time, 2 kHz wall-clock timers, window {n:g} s after {w:g} s warm-up, '
          f'{args.repeats} repeat(s); {_load_line()}')
    ceiling = {'default': [], fifo: []}
    bare = {name: [] for name in bare_setups}
    results = {name: [] for name in setups}
    for _ in range(args.repeats):
        for name in ceiling:
            try:
                ceiling[name].append(cyclic(n, fifo=name != 'default')['fraction'])
            except (subprocess.SubprocessError, ValueError, KeyError) as exc:
                print(f'cyclic loop ({name}) failed: {exc}')
        for name, fn in bare_setups.items():
            try:
                bare[name].append(fn())
            except Exception as exc:
                bare[name].append({'error': f'{type(exc).__name__}: {exc}'})
        for name, (_, fn) in setups.items():
            try:
                results[name].append(fn())
            except Exception as exc:
                results[name].append({'error': f'{type(exc).__name__}: {exc}'})
    summary = {'ceiling': {}, 'pingpong': {}}
    for name, fractions in ceiling.items():
        summary['ceiling'][name] = _summary(fractions)
        print(f'platform ceiling ({name}): a bare Python 2 kHz sleep loop, no ROS, ran '
              + _fmt(_summary([100 * f for f in fractions]), 1) + ' % of the periods')
    for name, runs in bare.items():
        rtt50 = _summary([r.get('rtt_ms', {}).get('p50') for r in runs])['median']
        rtt99 = _summary([r.get('rtt_ms', {}).get('p99') for r in runs])['median']
        summary['pingpong'][name] = {'rtt_p50_ms': rtt50, 'rtt_p99_ms': rtt99, 'runs': runs}
        errors = '; '.join(r['error'] for r in runs if 'error' in r)
        print(f'bare ping-pong ({name}): RTT p50/p99 = {rtt50:.3f}/{rtt99:.3f} ms, delivered '
              + _fmt(_summary([r.get('delivered_fraction') for r in runs]), 3)
              + '; its lone 2 kHz rclpy timer ran '
              + _fmt(_summary([100 * r['timer_fraction'] for r in runs
                               if 'timer_fraction' in r]), 1) + ' % of the periods'
              + (f'  ({errors})' if errors else ''))
    head = (f"{'set-up':34s} {'ticks %':>14s} {'recv %':>6s} {'0 Nm %':>6s} "
            f"{'period p50/p99':>15s} "
            f"{'|dev|p99':>8s} {'loop p50/p99':>15s} {'x RTT p50/p99':>13s} "
            f"{'lat probe p50/p99':>17s} {'wait p50':>8s} {'reused':>6s}")
    print(head + '\n' + '-' * len(head))
    for name, runs in results.items():
        good = [r for r in runs if 'error' not in r]
        errors = '; '.join(r['error'] for r in runs if 'error' in r)
        if not good:
            print(f'{name:34s} failed: {errors}')
            summary[name] = {'runs': runs}
            continue

        def med(path, good=good):
            vals = []
            for r in good:
                v = r
                for key in path:
                    v = v[key]
                vals.append(v)
            return _summary(vals)

        ref = summary['pingpong'][setups[name][0]]
        ticks = med(['ticks_fraction'])
        s = {'ticks_fraction': ticks, 'received_fraction': med(['received_fraction']),
             'period_p50_ms': med(['period_ms', 'p50']),
             'period_p99_ms': med(['period_ms', 'p99']),
             'period_dev_p99_ms': med(['period_dev_p99_ms']),
             'loop_p50_ms': med(['loop_ms', 'p50']), 'loop_p99_ms': med(['loop_ms', 'p99']),
             'lat_probe_p50_ms': med(['lat_probe_ms', 'p50']),
             'lat_probe_p99_ms': med(['lat_probe_ms', 'p99']),
             'wait_p50_ms': med(['wait_ms', 'p50']), 'reused_fraction': med(['reused_fraction']),
             'fallback_fraction': med(['fallback_fraction']),
             'bare': setups[name][0], 'runs': runs}
        s['ratio_to_rtt_p50'] = s['loop_p50_ms']['median'] / ref['rtt_p50_ms']
        s['ratio_to_rtt_p99'] = s['loop_p99_ms']['median'] / ref['rtt_p99_ms']
        summary[name] = s
        print(f"{name:34s} {100 * ticks['median']:5.1f} [{100 * ticks['min']:.0f}-"
              f"{100 * ticks['max']:.0f}] {100 * s['received_fraction']['median']:6.1f} "
              f"{100 * s['fallback_fraction']['median']:6.1f} "
              f"{s['period_p50_ms']['median']:7.3f}/{s['period_p99_ms']['median']:<7.3f} "
              f"{s['period_dev_p99_ms']['median']:8.3f} "
              f"{s['loop_p50_ms']['median']:7.3f}/{s['loop_p99_ms']['median']:<7.3f} "
              f"{s['ratio_to_rtt_p50']:6.2f}/{s['ratio_to_rtt_p99']:<6.2f} "
              f"{s['lat_probe_p50_ms']['median']:8.3f}/{s['lat_probe_p99_ms']['median']:<8.3f} "
              f"{s['wait_p50_ms']['median']:8.3f} {100 * s['reused_fraction']['median']:5.1f}%"
              + (f'  ({errors})' if errors else ''))
    print('targets: ticks >= 99 %, loop latency <= 1.5 x the bare RTT of the same scheduling '
          '(two hops each); times in ms, medians over repeats (ticks: [min-max])')
    return summary


def main(argv=None) -> int:
    """Parse the options, run the lockstep and real-time sections, print (and save) figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='a few seconds per item')
    parser.add_argument('--only', metavar='TEXT',
                        help='run only the real-time set-ups whose name contains TEXT')
    parser.add_argument('--json', type=Path, help='also write the figures to this JSON file')
    parser.add_argument('--repeats', type=int, help='runs per set-up (default 2; quick 1)')
    parser.add_argument('--lockstep-seconds', type=float,
                        help='simulated time per lockstep run [s] (default 4; quick 1)')
    parser.add_argument('--wall-cap', type=float,
                        help='wall-time cap of a lockstep run [s] (default 12; quick 5)')
    parser.add_argument('--realtime-seconds', type=float,
                        help='measured window of a real-time run [s] (default 4; quick 1.5)')
    parser.add_argument('--warmup', type=float, default=0.5,
                        help='real-time warm-up before the window [s]')
    parser.add_argument('--section', choices=('all', 'lockstep', 'realtime'), default='all')
    parser.add_argument('--_role', choices=('ping', 'pong', 'cyclic'), help=argparse.SUPPRESS)
    parser.add_argument('--_seconds', type=float, default=1.0, help=argparse.SUPPRESS)
    parser.add_argument('--_sched', help=argparse.SUPPRESS)  # "priority,cpu"
    args = parser.parse_args(argv)
    if args._role == 'cyclic':
        return _cyclic_main(args._seconds, int(args._sched or 0))
    if args._role:
        sched = tuple(int(x) for x in args._sched.split(',')) if args._sched else None
        return _role_main(args._role, args._seconds, sched)
    quick = args.quick
    args.repeats = args.repeats or (1 if quick else 2)
    args.lockstep_seconds = args.lockstep_seconds or (1.0 if quick else 4.0)
    args.wall_cap = args.wall_cap or (5.0 if quick else 12.0)
    args.realtime_seconds = args.realtime_seconds or (1.5 if quick else 4.0)
    print(f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '(unset)')}, "
          f'{os.cpu_count()} CPUs, load not controlled')
    sc, spec = _load()
    t_start = time.monotonic()
    figures = {'scenario': SCENARIO, 'controller': CONTROLLER, 'rate_hz': RATE_HZ,
               'options': {k: (str(v) if isinstance(v, Path) else v)
                           for k, v in vars(args).items() if not k.startswith('_')}}
    with tempfile.TemporaryDirectory(prefix='bench_nodes_') as tmp:
        workdir = Path(tmp)
        if args.section in ('all', 'lockstep'):
            figures['lockstep'] = run_lockstep(sc, spec, args, workdir)
        if args.section in ('all', 'realtime'):
            figures['realtime'] = run_realtime(sc, spec, args, workdir)
    figures['total_wall_s'] = time.monotonic() - t_start
    print(f"\ntotal {figures['total_wall_s']:.0f} s")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
