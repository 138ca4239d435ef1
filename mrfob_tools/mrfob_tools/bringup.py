"""``ros2 run mrfob_tools bringup``: the four nodes (and the recorder) from one terminal.

    ros2 run mrfob_tools bringup [--preset validation|simulation|two_joints]
                                 [--timing realtime|lockstep] [--record DIR] [--duration S]

does what a launch file would, with the processes the README otherwise starts by hand:
``ros2 run`` of ``actuator``, ``environment`` (mrfob_sim), ``controller`` and ``reference``
(mrfob_control), each with its package's installed preset (``share/<pkg>/config/<preset>.yaml``
from the ament index), and with ``--record DIR`` the recorder (``ros2 run mrfob_tools record
-o DIR``). Lockstep adds ``-p timing:=lockstep`` to every node and ``use_sim_time`` to
controller, reference and recorder; the actuator then waits for the recorder's subscription
before its first step, so that the bag starts at t = 0.

Every line a process prints is shown prefixed with its name (``[controller] ...``, as
``ros2 launch`` does). Once every node is in the ROS graph one line says so::

    bringup: 4 nodes up (realtime, preset validation), recording DIR; Ctrl-C to stop

Ctrl-C or SIGTERM (or the end of ``--duration``: wall seconds in real time, simulated seconds
in lockstep, where the actuator ends the run) stops the nodes, then the recorder (which closes
the bag and prints its counters), and reaps every process: exit status 0. A node that exits on
its own stops the others too: exit status 1, with its name and its last lines. 2: bad
arguments.

:class:`Bringup` is the same as a class (``start``, ``wait_ready``, ``watch``, ``stop``; a
context manager) for tools that run the system and do something while it runs.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping, Sequence
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import threading
import time

from mrfob_tools.cli import CommandParser, report_error
from mrfob_tools.presets import installed_config
from mrfob_tools.processes import start_group, stop_groups

__all__ = ['NODES', 'RECORDER', 'Bringup', 'BringupError', 'available_presets', 'main']

# (package, executable) in start order; the actuator, which starts a lockstep run, last.
NODES = (('mrfob_control', 'controller'), ('mrfob_control', 'reference'),
         ('mrfob_sim', 'environment'), ('mrfob_sim', 'actuator'))
RECORDER = 'recorder'
_RECORDER_NODE = 'mrfob_recorder'  # the recorder's node name in the graph (record_node.py)
_LAST_LINES = 20  # lines kept per process for the report of a node that died


class BringupError(RuntimeError):
    """The system did not come up, or a process of it ended on its own; the message says which."""


def available_presets() -> list[str]:
    """Names of the presets both node packages install (``share/<pkg>/config/*.yaml``)."""
    names = None
    for package in {p for p, _ in NODES}:
        found = {f.stem for f in installed_config(package).glob('*.yaml')}
        names = found if names is None else names & found
    return sorted(names or ())


def _actuator_interface(preset_file: Path) -> str:
    import yaml

    with open(preset_file, encoding='utf-8') as f:
        data = yaml.safe_load(f) or {}
    params = (data.get('actuator') or {}).get('ros__parameters') or {}
    return str(params.get('interface', 'mrfob'))


class Bringup:
    """The four nodes (and optionally the recorder) as ``ros2 run`` processes.

    Parameters
    ----------
    preset : name of the installed preset of mrfob_sim and mrfob_control.
    timing : ``realtime`` (wall-clock timers) or ``lockstep`` (simulation time, exact).
    record : bag directory for the recorder; None: no recorder.
    duration : lockstep only: the actuator ends the run at this simulation time [s].
    output : receives every line of every process, prefixed ``[name] ``, and the bringup's
        own lines (default: printed on stdout).
    node_args : extra ``--ros-args`` arguments per process name (e.g. ``{'reference':
        ['-p', 'rate_hz:=100.0']}``), appended after the preset's.
    env : the processes' environment (default: this process's).

    Use as ``with Bringup(...) as b: b.wait_ready(); ...``; leaving the block stops
    everything.
    """

    def __init__(self, preset: str = 'validation', *, timing: str = 'realtime',
                 record: Path | str | None = None, duration: float | None = None,
                 output: Callable[[str], None] | None = None,
                 node_args: Mapping[str, Sequence[str]] | None = None,
                 env: Mapping[str, str] | None = None) -> None:
        if timing not in ('realtime', 'lockstep'):
            msg = f'timing = {timing!r} must be realtime or lockstep'
            raise ValueError(msg)
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            msg = f'duration = {duration} must be > 0'
            raise ValueError(msg)
        if duration is not None and timing != 'lockstep':
            msg = 'duration is the lockstep run length; in real time stop the bringup instead'
            raise ValueError(msg)
        presets = available_presets()
        if preset not in presets:
            msg = f'preset {preset!r} is not installed (available: {", ".join(presets)})'
            raise ValueError(msg)
        unknown = set(node_args or {}) - {n for _, n in NODES} - {RECORDER}
        if unknown:
            msg = f'node_args for unknown processes {sorted(unknown)}'
            raise ValueError(msg)
        self.preset = preset
        self.timing = timing
        self.record = None if record is None else Path(record)
        self.duration = duration
        self.node_args = {k: list(v) for k, v in (node_args or {}).items()}
        self.env = dict(os.environ if env is None else env)
        # Child output goes through a pipe: make Python's and rcutils' output line by line.
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self.env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '1')
        self._output = output or (lambda line: print(line, flush=True))
        self._lock = threading.Lock()
        self.processes: dict[str, subprocess.Popen] = {}
        self._last: dict[str, deque[str]] = {}
        self._readers: list[threading.Thread] = []
        self._ready: set[str] = set()  # processes that printed their ready line
        self._pending: dict[str, list[str]] = {}  # commands not started yet
        self._warned = False
        self._stopping = False
        self._stopped = False
        self._graph = None  # (context, node) of the graph probe, made by wait_ready

    # ---------------------------------------------------------------- commands
    @property
    def node_names(self) -> list[str]:
        """The node processes' names, in start order."""
        return [name for _, name in NODES]

    def commands(self) -> dict[str, list[str]]:
        """Return {process name: command line} in start order (the recorder first)."""
        ros2 = shutil.which('ros2', path=self.env.get('PATH'))
        if ros2 is None:
            msg = 'no ros2 command on PATH (run through scripts/in_env)'
            raise BringupError(msg)
        lockstep = self.timing == 'lockstep'
        cmds = {}
        if self.record is not None:
            cmds[RECORDER] = [ros2, 'run', 'mrfob_tools', 'record', '-o', str(self.record)]
            extra = (['-p', 'use_sim_time:=true'] if lockstep else []) \
                + self.node_args.get(RECORDER, [])
            if extra:
                cmds[RECORDER] += ['--ros-args', *extra]
        for package, name in NODES:
            preset = installed_config(package) / f'{self.preset}.yaml'
            args = ['--params-file', str(preset)]
            if lockstep:
                args += ['-p', 'timing:=lockstep']
                if name in ('controller', 'reference'):
                    args += ['-p', 'use_sim_time:=true']
                if name == 'actuator':
                    args += self._lockstep_actuator_args(preset)
            cmds[name] = [ros2, 'run', package, name, '--ros-args', *args,
                          *self.node_args.get(name, [])]
        return cmds

    def _lockstep_actuator_args(self, preset: Path) -> list[str]:
        args = []
        if self.duration is not None:
            args += ['-p', f'duration:={float(self.duration)!r}']
        if self.record is not None:
            # The others are up when the actuator starts (wait_ready), but the recorder sees
            # the actuator's topics only then: the first step waits for actuator_state's
            # subscribers (environment, controller with the mrfob interface, recorder) and
            # the start delay lets the recorder's /clock and sim_ground_truth readers match.
            n = 3 if _actuator_interface(preset) == 'mrfob' else 2
            args += ['-p', f'wait_for_subscribers:={n}', '-p', 'start_delay:=0.5']
        return args

    # ---------------------------------------------------------------- running
    def say(self, line: str) -> None:
        """Send one line to the output (between whole lines of the processes)."""
        with self._lock:
            self._output(line)

    def _pump(self, name: str, stream) -> None:
        last = self._last[name]
        # What the process prints once it is built: every node logs "ready: ..." (the
        # controller once configured), the recorder "recording to DIR".
        ready = 'recording to ' if name == RECORDER else f'[{name}]: ready: '
        for raw in iter(stream.readline, ''):
            line = raw.rstrip('\n')
            last.append(line)
            if ready in line:
                self._ready.add(name)
            self.say(f'[{name}] {line}')
        stream.close()

    def start(self) -> None:
        """Start the processes (the recorder first), each leading its own process group.

        In lockstep the actuator, which starts the run, is held back: :meth:`wait_ready`
        starts it once the others are up, so that the bag holds every step from t = 0.
        """
        if self.processes:
            msg = 'already started'
            raise BringupError(msg)
        if self.record is not None and self.record.exists():
            msg = f'{self.record} exists already: choose another --record folder'
            raise BringupError(msg)
        self._pending = self.commands()
        try:
            for name in list(self._pending):
                if name == 'actuator' and self.timing == 'lockstep':
                    break
                self._start(name)
        except BaseException:
            self.stop()
            raise

    def _start(self, name: str) -> None:
        p = start_group(self._pending.pop(name), env=self.env, stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT, text=True, bufsize=1, errors='replace')
        self.processes[name] = p
        self._last[name] = deque(maxlen=_LAST_LINES)
        reader = threading.Thread(target=self._pump, args=(name, p.stdout),
                                  name=f'bringup-{name}', daemon=True)
        reader.start()
        self._readers.append(reader)

    def last_lines(self, name: str) -> list[str]:
        """Return the last lines process ``name`` printed (at most 20)."""
        return list(self._last.get(name, ()))

    def exited(self) -> dict[str, int]:
        """Return {name: exit status} of the processes that have ended."""
        return {n: p.returncode for n, p in self.processes.items() if p.poll() is not None}

    def _died(self, name: str, status: int) -> BringupError:
        lines = '\n'.join(f'  {line}' for line in self.last_lines(name)) or '  (no output)'
        how = f'signal {-status}' if status < 0 else f'status {status}'
        return BringupError(f'{name} exited on its own ({how}); its last lines:\n{lines}')

    def _finished(self, name: str, status: int | None) -> bool:
        """Whether ``name`` ending with ``status`` is the normal end of a lockstep run."""
        return name == 'actuator' and status == 0 and self.duration is not None

    def _graph_node(self):
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        if self._graph is None:
            context = rclpy.Context()
            # The processes' domain (their env), which need not be this process's.
            domain = self.env.get('ROS_DOMAIN_ID', '').strip()
            rclpy.init(context=context, domain_id=int(domain) if domain else None,
                       signal_handler_options=SignalHandlerOptions.NO)
            # Hidden (leading underscore): not listed by `ros2 node list`.
            self._graph = (context, rclpy.create_node('_mrfob_bringup', context=context))
        return self._graph[1]

    def _not_up(self) -> list[str]:
        """Return the started processes that are not up yet (see :meth:`wait_ready`)."""
        node = self._graph_node()
        seen = [n for n, ns in node.get_node_names_and_namespaces() if ns == '/']
        missing = []
        for name, p in self.processes.items():
            in_graph = (_RECORDER_NODE if name == RECORDER else name) in seen
            # A short lockstep run may be over before the graph is looked at.
            if name not in self._ready or not (in_graph or self._finished(name, p.poll())):
                missing.append(name)
        if RECORDER in self.processes and not missing:
            # The recorder subscribes to a topic once it sees its publisher (every 0.5 s).
            for topic, types in node.get_topic_names_and_types():
                if not (types[0].startswith('mrfob_interfaces/') or topic == '/parameter_events'):
                    continue
                if node.get_publishers_info_by_topic(topic) and not any(
                        i.node_name == _RECORDER_NODE
                        for i in node.get_subscriptions_info_by_topic(topic)):
                    missing.append(f'{RECORDER} ({topic})')
        doubles = sorted({n for n in seen if seen.count(n) > 1} & {*self.processes,
                                                                     _RECORDER_NODE})
        if doubles and not self._warned:
            self._warned = True
            self.say(f'bringup: warning: more than one node named {", ".join(doubles)} in '
                     f'ROS_DOMAIN_ID={self.env.get("ROS_DOMAIN_ID", "0")}: another system runs '
                     'in this domain')
        return missing

    def wait_ready(self, timeout: float = 60.0, *, cancel: Callable[[], bool] | None = None,
                   poll: float = 0.1) -> bool:
        """Return True once every node (and the recorder) is up.

        Up: in the ROS graph, and its ready line printed (a node's ``ready: ...`` log line,
        the recorder's ``recording to DIR``), so that the controller is configured; with the
        recorder, it subscribes to every mrfob topic that has a publisher. In lockstep the
        actuator is started once the other processes are up. Returns False if ``cancel()``
        becomes true first. Raises BringupError when a process ends before (naming it, with
        its last lines) or when ``timeout`` [s] passes first (naming what is not up).
        """
        deadline = time.monotonic() + timeout
        while not (cancel and cancel()):
            for name, status in self.exited().items():
                if not self._finished(name, status):
                    raise self._died(name, status)
            missing = self._not_up()
            if not missing and not self._pending:
                return True
            if not missing:
                for name in list(self._pending):
                    self._start(name)
                continue
            if time.monotonic() > deadline:
                msg = f'not up after {timeout:g} s: {", ".join(missing)}'
                raise BringupError(msg)
            time.sleep(poll)
        return False

    def ready_line(self) -> str:
        """Return the one line printed once the system is up."""
        what = f'recording {self.record}' if self.record is not None else 'not recording'
        return (f'bringup: {len(NODES)} nodes up ({self.timing}, preset {self.preset}), {what}; '
                'Ctrl-C to stop')

    def watch(self, until: Callable[[], bool], poll: float = 0.05) -> None:
        """Block until ``until()`` is true or a process ends.

        A lockstep actuator that ends with status 0 after ``duration`` ends the run normally;
        any other process that ends raises BringupError (name, status, last lines).
        """
        while not until():
            for name, status in self.exited().items():
                if self._finished(name, status):
                    return
                raise self._died(name, status)
            time.sleep(poll)

    def stop(self, grace: float = 15.0) -> None:
        """Stop the nodes (SIGINT), then the recorder (so the bag is closed); reap them all.

        A process still running ``grace`` [s] after its signal is killed. Safe to call twice.
        """
        if self._stopped:
            return
        self._stopped = True
        nodes = [p for n, p in self.processes.items() if n != RECORDER]
        stop_groups(nodes, grace=grace)
        if RECORDER in self.processes:
            stop_groups([self.processes[RECORDER]], grace=grace)
        for reader in self._readers:
            reader.join(timeout=5.0)
        if self._graph is not None:
            import rclpy

            context, node = self._graph
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            self._graph = None

    def __enter__(self) -> Bringup:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _parser(presets: Sequence[str]) -> CommandParser:
    p = CommandParser(prog='bringup', description='Start the actuator, environment, controller '
                      'and reference nodes (and the recorder) as ros2 run processes with a '
                      'preset, as a launch file would; Ctrl-C stops them all.')
    p.add_argument('--preset', default='validation', choices=presets,
                   help='installed parameter preset of mrfob_sim and mrfob_control')
    p.add_argument('--timing', default='realtime', choices=('realtime', 'lockstep'),
                   help='realtime: wall-clock timers; lockstep: simulation time, exact')
    p.add_argument('--record', type=Path, default=None, metavar='DIR',
                   help='record every mrfob topic into this new bag directory')
    p.add_argument('--duration', type=float, default=None, metavar='S',
                   help='stop after S seconds: wall time in real time, simulation time in '
                        'lockstep (default: until Ctrl-C)')
    p.add_argument('--timeout', type=float, default=60.0, metavar='S',
                   help='give up when the nodes are not all up after S seconds')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the system until Ctrl-C, SIGTERM or --duration; return the exit status."""
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    try:
        presets = available_presets()
    except Exception as exc:  # noqa: BLE001 (no ament index: one line, no traceback)
        return report_error('bringup', f'cannot find the installed presets: {exc}', 2)
    opts = _parser(presets).parse_args(sys.argv[1:] if argv is None else list(argv))
    if opts.duration is not None and not (math.isfinite(opts.duration) and opts.duration > 0):
        return report_error('bringup', f'--duration {opts.duration} must be > 0', 2)
    if opts.record is not None and opts.record.exists():
        return report_error('bringup', f'--record {opts.record} exists already', 2)
    if shutil.which('ros2') is None:
        return report_error('bringup', 'no ros2 command on PATH (run through scripts/in_env)', 2)
    lockstep = opts.timing == 'lockstep'
    bringup = Bringup(opts.preset, timing=opts.timing, record=opts.record,
                      duration=opts.duration if lockstep else None)
    status = 0
    try:
        bringup.start()
        if bringup.wait_ready(opts.timeout, cancel=lambda: bool(stop)):
            bringup.say(bringup.ready_line())
        end = None if opts.duration is None or lockstep else time.monotonic() + opts.duration
        bringup.watch(lambda: bool(stop) or (end is not None and time.monotonic() >= end))
        bringup.say('bringup: stopping the nodes' + (', then the recorder'
                                                       if opts.record is not None else ''))
    except BringupError as exc:
        bringup.say(f'bringup: {exc}')
        status = 1
    finally:
        # A second Ctrl-C while stopping must not leave processes behind.
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        bringup.stop()
    if status == 0:
        bringup.say('bringup: all processes stopped')
    return status


if __name__ == '__main__':
    sys.exit(main())
