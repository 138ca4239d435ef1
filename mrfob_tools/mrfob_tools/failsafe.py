"""Kill a node of the loop, time the zero-torque flag; measure the gaps its timeouts must exceed.

The four nodes as ``ros2 run`` processes in real time with the validation presets (Fig. 7
set-up, 2 kHz) and a probe that takes every ``actuator_state`` with the middleware's source
and reception times (system clock), so the figures do not depend on how fast the probe runs:

- :func:`run_kills` SIGKILLs the controller or the environment at random phases, restarting it
  in between, and returns each kill-to-flag delay: the first state received with
  ``command_timeout`` / ``environment_lost`` and tau_m = 0 (the actuator's decision plus one
  send, so a send blocked behind a dead peer shows in it), and the loop's health before the
  kills (states per second, ``loop_latency`` percentiles); :func:`run_kill_phases` does so
  for several parameter sets on one stack, restarting only what a set changes;
- :func:`arrival_gaps` records an undisturbed loop and returns, per second, the longest gap
  between command arrivals and between environment states as the actuator measures them
  (its /diagnostics): what ``command_timeout`` and ``environment_timeout`` must exceed.

Used by ``benchmarks/bench_failsafe.py`` (docs/reliability.md) and tests/faults. The caller
chooses the ROS environment (domain, discovery range, transport) through ``env``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
import random
import signal
import time

import numpy as np

from mrfob_tools.presets import installed_config
from mrfob_tools.processes import signal_group, start_group, stop_groups

__all__ = ['FLAG', 'LAYOUTS', 'LoopProcesses', 'OVER_MS', 'Probe', 'arrival_gaps',
           'run_kill_phases', 'run_kills']

NODES = {
    'controller': ('mrfob_control', 'controller', 'mrfob_control'),
    'reference': ('mrfob_control', 'reference', 'mrfob_control'),
    'environment': ('mrfob_sim', 'environment', 'mrfob_sim'),
    'actuator': ('mrfob_sim', 'actuator', 'mrfob_sim'),
}
OVER_MS = (10, 25, 50, 75, 100, 150)  # [ms] --timeouts: windows whose longest gap exceeds
FLAG = {'controller': 'command_timeout', 'environment': 'environment_lost'}


# Process layouts: ``each``, one `ros2 run` process per node; ``composed``, the plant and the
# reference composed in one process (``compose``) and the controller alone, the layout in which
# a robot's controller runs apart from the hardware's driver.
LAYOUTS = {'each': ('environment', 'reference', 'controller', 'actuator'),
           'composed': ('plant', 'controller')}
_COMPOSED = ('actuator', 'environment', 'reference')  # the nodes of process 'plant'


class LoopProcesses:
    """The four nodes as process groups (:data:`LAYOUTS`), restartable one by one."""

    def __init__(self, workdir: Path, env: dict[str, str], fifo: bool = False,
                 params: dict[str, list[str]] | None = None, layout: str = 'each') -> None:
        self.workdir, self.env, self.procs, self.starts = workdir, env, {}, {}
        self.fifo = fifo
        self.params = params or {}  # node -> ['name:=value', ...] over its preset
        self.layout = layout
        self.names = LAYOUTS[layout]  # the processes, in start order

    def start(self, name: str) -> None:
        """Start (or restart) process ``name``; its log goes to ``<name>_<n>.log``."""
        nodes = _COMPOSED if name == 'plant' else (name,)
        self.starts[name] = self.starts.get(name, 0) + 1
        log = self.workdir / f'{name}_{self.starts[name]}.log'
        args = []
        for share in dict.fromkeys(NODES[n][2] for n in nodes):
            args += ['--params-file', str(installed_config(share) / 'validation.yaml')]
        if self.fifo:  # SCHED_FIFO, no CPU pinning (three 2 kHz nodes overload one core)
            args += ['-p', 'sched_priority:=50']
        for node in nodes:  # node-prefixed (rcl's node:name:=value) in a composed process
            prefix = f'{node}:' if len(nodes) > 1 else ''
            for assignment in self.params.get(node, []):
                args += ['-p', prefix + assignment]
        if name == 'plant':
            cmd = ['ros2', 'run', 'mrfob_tools', 'compose', *_COMPOSED]
        else:
            pkg, exe, _ = NODES[name]
            cmd = ['ros2', 'run', pkg, exe]
        self.procs[name] = start_group([*cmd, '--ros-args', *args], log=log, env=self.env)

    def process_of(self, node: str) -> str:
        """Return the name of the process that runs ``node``."""
        return 'plant' if node in _COMPOSED and 'plant' in self.names else node

    def restart(self, name: str) -> None:
        """Stop process ``name`` (SIGINT, SIGKILL after 15 s) and start it again."""
        stop_groups([self.procs[name]], grace=15.0)
        self.start(name)

    def kill(self, name: str) -> int:
        """SIGKILL ``name``'s group; return the wall time of the kill [ns, system clock]."""
        t = time.time_ns()
        signal_group(self.procs[name], signal.SIGKILL)
        self.procs[name].wait()
        return t

    def stop(self) -> None:
        """SIGINT every node, SIGKILL the ones alive after 15 s."""
        stop_groups(self.procs.values(), grace=15.0)


class Probe:
    """Samples as the middleware saw them, per topic.

    ``rows['actuator_state']``: (received [ns], published [ns], command_timeout,
    environment_lost, tau_m, loop_latency [s]); other topics: (received, published, sequence
    number). Both times are the middleware's (system clock): ``source_timestamp`` is when the
    publisher wrote the sample, ``received_timestamp`` when it reached this reader, so the
    figures do not depend on how fast this process takes them.
    """

    def __init__(self, topics: tuple[str, ...] = ('actuator_state',)) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from mrfob_interfaces.msg import ActuatorState, EnvironmentState, TorqueCommand

        types = {'actuator_state': ActuatorState, 'environment_state': EnvironmentState,
                 'tau_m_cmd': TorqueCommand}
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('failsafe_probe', context=self.context)
        self.by_topic: dict[str, list[tuple]] = {t: [] for t in topics}
        self.rows = self.by_topic.get('actuator_state', [])
        # Best effort to match the publishers, a deep history so nothing is overwritten here.
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        for topic in topics:
            self.node.create_subscription(types[topic], topic, self._taker(topic), qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _taker(self, topic: str):
        rows = self.by_topic[topic]
        if topic == 'actuator_state':
            def take(m, info) -> None:
                rows.append((info['received_timestamp'], info['source_timestamp'],
                             m.command_timeout, m.environment_lost, m.tau_m, m.loop_latency))
        else:
            def take(_m, info) -> None:
                rows.append((info['received_timestamp'], info['source_timestamp'],
                             info['publication_sequence_number']))
        return take

    def spin_until(self, cond, timeout: float) -> bool:
        """Spin until ``cond()`` or ``timeout`` [s]; return whether ``cond()`` held.

        ``cond`` is asked every 5 ms, not after every sample: at 2 kHz a check per sample
        cost this process about 0.4 of a core beside the loop it measures (and the figures
        are the middleware's receive times of the rows, not the times a check ran). rclpy's
        EventsExecutor would take the samples cheaper still, but it fails on a callback
        that takes the message info ("SystemError: null argument to internal routine").
        """
        now = time.monotonic()
        end, check = now + timeout, now
        while now < end:
            self.executor.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            if now >= check:
                if cond():
                    return True
                check = now + 0.005
        return cond()

    def clean_for(self, seconds: float, flags=(2, 3), timeout: float = 60.0,
                  since_ns: int = 0) -> bool:
        """Wait until the last ``seconds`` of states carry none of ``flags`` and keep coming.

        ``flags``: row indices (2 command_timeout, 3 environment_lost). ``since_ns``: those
        seconds must all be received after this time [ns, system clock], e.g. a restart of the
        actuator, whose last states before it would pass for a clean loop.
        """
        def ok() -> bool:
            # Judged on the middleware's receive times, not on when this process took the
            # samples: a probe that lags behind 2 kHz must not read as an unclean loop.
            newest = self.rows[-1][0]
            if newest < time.time_ns() - 1e9:
                return False  # states must still be coming
            start = newest - seconds * 1e9
            recent = 0
            for r in reversed(self.rows):  # newest first, back to the window's start
                if r[0] < start:
                    break
                if any(r[f] for f in flags):
                    return False
                recent += 1
            return recent > 50 and self.rows[0][0] <= start and start >= since_ns
        return self.spin_until(lambda: bool(self.rows) and ok(), timeout)

    def close(self) -> None:
        """Destroy the probe's node and context."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def loop_health(rows: list[tuple]) -> dict:
    """States per second and loop latency percentiles of undisturbed rows."""
    if len(rows) < 2:
        return {'states/s': float('nan'), 'latency p50 [ms]': float('nan'),
                'latency p99 [ms]': float('nan')}
    recv = np.array([r[0] for r in rows])
    lat = np.array([r[5] for r in rows], dtype=float)
    lat = lat[np.isfinite(lat)]
    return {'states/s': (len(rows) - 1) / ((recv[-1] - recv[0]) * 1e-9),
            'latency p50 [ms]': float(np.median(lat) * 1e3) if lat.size else float('nan'),
            'latency p99 [ms]': float(np.percentile(lat, 99) * 1e3) if lat.size else float('nan')}


def run_kills(nodes: Sequence[str], kills: int, workdir: Path, env: dict,
              seed: int = 1, fifo: bool = False, log: Callable[[str], None] | None = None,
              params: dict[str, list[str]] | None = None, layout: str = 'each',
              health_seconds: float = 3.0) -> dict[str, dict]:
    """Start the stack, kill each of ``nodes`` ``kills`` times in turn; {node: its result}.

    One start-up serves every node. ``params`` ({node: ['name:=value', ...]}) sets parameters
    over the nodes' preset; ``layout`` is one of :data:`LAYOUTS` (``composed``: only the
    controller has a process of its own to kill).

    Each result holds ``delays`` (kill -> flagged state received) and ``stamps`` (kill -> its
    source time), both [ms], ``misses`` (kills not flagged within 10 s) and
    :func:`loop_health` over ``health_seconds`` of undisturbed loop before the kills (none
    when 0). ``log`` gets one line per kill. Raises RuntimeError if the loop does not come up
    or recover (the nodes' logs are in ``workdir``).
    """
    return run_kill_phases({'': params or {}}, nodes, kills, workdir, env, seed, fifo, log,
                           layout, health_seconds)['']


def run_kill_phases(phases: dict[str, dict[str, list[str]]], nodes: Sequence[str], kills: int,
                    workdir: Path, env: dict, seed: int = 1, fifo: bool = False,
                    log: Callable[[str], None] | None = None, layout: str = 'each',
                    health_seconds: float = 3.0) -> dict[str, dict[str, dict]]:
    """:func:`run_kills` for each parameter set of ``phases``, on one stack: {phase: results}.

    ``phases`` maps a name to the ``params`` of that phase, in order. Between two phases only
    the processes whose parameters change are restarted (SIGINT, then started with the new
    ones), and the loop must run clean for 1 s again before the next kills.
    """
    for name in nodes:
        if name not in LAYOUTS[layout]:
            raise ValueError(f'{name} has no process of its own in layout {layout}')
    rng = random.Random(seed)
    first = dict(next(iter(phases.values()), {}))
    stack, probe = LoopProcesses(workdir, env, fifo, first, layout), Probe()
    results: dict[str, dict[str, dict]] = {}
    try:
        for name in stack.names:
            stack.start(name)
        for phase, params in phases.items():
            changed = {stack.process_of(node) for node in {*params, *stack.params}
                       if params.get(node, []) != stack.params.get(node, [])}
            stack.params = dict(params)
            for name in sorted(changed):  # none for the first phase: it started with them
                stack.restart(name)
            if not probe.clean_for(1.0, timeout=90.0, since_ns=time.time_ns()):
                which = f' for phase {phase}' if phase else ''
                raise RuntimeError(f'the loop did not come up clean{which} (logs in {workdir})')
            health = {}
            if health_seconds > 0:
                t_health = time.time_ns()
                probe.spin_until(lambda: False, health_seconds)  # undisturbed, for health
                health = loop_health([r for r in probe.rows if r[0] >= t_health])
            results[phase] = {name: {**_kill_series(stack, probe, name, kills, rng, log),
                                     **health} for name in nodes}
    finally:
        stack.stop()
        probe.close()
    return results


def _kill_series(stack: LoopProcesses, probe: Probe, node: str, kills: int, rng, log) -> dict:
    """Kill ``node`` ``kills`` times, restarting it after each; the delays (run_kills)."""
    delays, stamps, misses = [], [], 0  # [ms] kill -> received, kill -> published
    flag = 2 if node == 'controller' else 3
    for i in range(kills):
        probe.spin_until(lambda: False, rng.uniform(0.0, 0.5))
        n0 = len(probe.rows)
        t_kill = stack.kill(node)

        def cut(n0=n0, t_kill=t_kill) -> bool:
            return any(r[flag] and r[4] == 0.0 and r[1] >= t_kill for r in probe.rows[n0:])
        said = 'not flagged within 10 s'
        if probe.spin_until(cut, 10.0):
            first = next(r for r in probe.rows[n0:]
                         if r[flag] and r[4] == 0.0 and r[1] >= t_kill)
            delays.append((first[0] - t_kill) * 1e-6)
            stamps.append((first[1] - t_kill) * 1e-6)
            said = f'received {delays[-1]:7.1f} ms, published {stamps[-1]:7.1f} ms'
        else:
            misses += 1
        if log is not None:
            log(f'  {node} kill {i + 1:2d}/{kills}: {said}')
        stack.start(node)
        # Recovered: the restarted node's own flag is gone (under load the other one may
        # still come and go: that is what the loaded rows measure).
        if not probe.clean_for(0.3, flags=(flag,), timeout=60.0):
            raise RuntimeError(f'the loop did not recover after kill {i + 1} of the {node} '
                               f'(logs in {stack.workdir})')
    return {'delays': delays, 'stamps': stamps, 'misses': misses}


def arrival_gaps(seconds: float, workdir: Path, env: dict, fifo: bool = False) -> list[dict]:
    """Return the longest arrival gaps [ms] the actuator saw, per second, over ``seconds``.

    From the actuator's own /diagnostics ('longest command gap [s]', 'longest environment
    gap [s]': callback arrival times, what its command_timeout and environment_timeout
    watch), so the figures do not depend on this probe keeping up with 2 kHz; with several
    joints 'longest environment gap [s]' is the longest of any one joint's. Each row also
    carries ``writer deaths``: the actuator's /diagnostics counter of the times it found every
    writer process of an input gone (``mrfob_control.ros.writers``) over the run; nothing is
    killed, so every one is a false cut.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from diagnostic_msgs.msg import DiagnosticArray

    stack = LoopProcesses(workdir, env, fifo)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('failsafe_gaps', context=context)
    windows: list[dict] = []

    def take(msg) -> None:
        for st in msg.status:
            if st.name == 'actuator: plant':
                windows.append({kv.key: kv.value for kv in st.values})
    node.create_subscription(DiagnosticArray, '/diagnostics', take, 50)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin(until, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if until():
                return True
        return False
    try:
        for name in ('environment', 'reference', 'controller', 'actuator'):
            stack.start(name)
        # Running: a window in which both inputs came (and 3 s more for the start-up).
        if not spin(lambda: any(float(w.get('longest command gap [s]', 0)) > 0 for w in
                                windows), 90.0):
            raise RuntimeError(f'the loop did not come up (logs in {workdir})')
        spin(lambda: False, 3.0)
        n0 = len(windows)
        spin(lambda: len(windows) >= n0 + seconds, seconds + 30.0)
    finally:
        stack.stop()
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    out = []
    deaths = (int(windows[-1].get('writer deaths', 0))
              - int(windows[n0 - 1].get('writer deaths', 0)))
    for label, key in (('command (tau_m_cmd)', 'longest command gap [s]'),
                       ('environment_state', 'longest environment gap [s]')):
        g = np.array([float(w[key]) for w in windows[n0:]]) * 1e3
        out.append({'topic': label, 'windows': g.size, 'p50': float(np.median(g)),
                    'p90': float(np.percentile(g, 90)), 'max': float(g.max()),
                    'over': {ms: int(np.count_nonzero(g > ms)) for ms in OVER_MS},
                    'writer deaths': deaths})
    return out
