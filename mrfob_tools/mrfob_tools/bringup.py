"""``ros2 run mrfob_tools bringup``: a preset's nodes (and the recorder) from one terminal.

    ros2 run mrfob_tools bringup [--preset NAME] [--timing realtime|lockstep] [--record DIR]
                                 [--duration S] [--processes one|each|GROUPS]

does what a launch file would, with each package's installed preset
(``share/<pkg>/config/<preset>.yaml`` from the ament index) and, with ``--record DIR``, the
recorder. The nodes are the sections of the preset's two files: actuator, environment,
controller and reference for the one-joint and N-joint presets (``validation``,
``two_joints``, ...); the arm, its outer loop and the controller for ``arm``
(:data:`KNOWN_NODES`). Where the nodes run (``--processes``):

- ``one`` (default): every node and the recorder in one process, composed
  (:mod:`mrfob_tools.compose`: one executor, one real-time schedule, the actuator and the
  environment one plant in memory) — the cheapest layout;
- ``each``: every node as its own ``ros2 run`` process, and the recorder's: what the README's
  by-hand run does;
- a split of your own, processes separated by ``/`` and nodes by ``,``, e.g.
  ``actuator,environment,reference,recorder/controller``: the plant side in one process and
  the controller in another, as on a robot.

Lockstep adds ``timing:=lockstep`` (and simulation time where a node needs it) and starts the
process with the plant (the actuator, or the arm) last, which waits for its readers in other
processes, so the bag holds every step from t = 0. Every line a process prints is shown
prefixed with its name (``[controller] ...``; a composed process is named after its nodes,
``[all]`` for all), as ``ros2 launch`` does. Once everything is up one line says so::

    bringup: 4 nodes up in 1 process (realtime, preset validation), recording DIR; Ctrl-C to stop

Ctrl-C or SIGTERM (or the end of ``--duration``: wall seconds in real time, simulated seconds
in lockstep, where the plant ends the run) stops the nodes, then the recorder (which closes
the bag and prints its counters), and reaps every process: exit status 0. A process that
exits on its own stops the others too: exit status 1, with its name and its last lines. 2: bad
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
import tempfile
import threading
import time

from mrfob_tools.cli import CommandParser, report_error
from mrfob_tools.presets import installed_config
from mrfob_tools.processes import start_group, stop_groups

__all__ = ['KNOWN_NODES', 'NODES', 'PLANTS', 'RECORDER', 'Bringup', 'BringupError',
           'available_presets', 'layout', 'main', 'preset_nodes']

# Every node a preset may name, (package, executable) in start order: the plants (the
# actuator, the arm), which start a lockstep run, last.
KNOWN_NODES = (('mrfob_control', 'controller'), ('mrfob_control', 'reference'),
               ('mrfob_sim', 'outer_loop'), ('mrfob_sim', 'environment'),
               ('mrfob_sim', 'actuator'), ('mrfob_sim', 'arm'))
# The nodes of the one-joint (and N-joint) presets, in start order.
NODES = (('mrfob_control', 'controller'), ('mrfob_control', 'reference'),
         ('mrfob_sim', 'environment'), ('mrfob_sim', 'actuator'))
PLANTS = ('actuator', 'arm')
RECORDER = 'recorder'
_PACKAGE = {name: package for package, name in KNOWN_NODES}
_RECORDER_NODE = 'mrfob_recorder'  # the recorder's node name in the graph (record_node.py)
_SIM_TIME = ('controller', 'reference', 'outer_loop')  # lockstep: simulation time
_LAST_LINES = 20  # lines kept per process for the report of a node that died
LAYOUTS = ('one', 'each')


class BringupError(RuntimeError):
    """The system did not come up, or a process of it ended on its own; the message says which."""


def available_presets() -> list[str]:
    """Names of the presets both node packages install (``share/<pkg>/config/*.yaml``)."""
    names = None
    for package in {p for p, _ in KNOWN_NODES}:
        found = {f.stem for f in installed_config(package).glob('*.yaml')}
        names = found if names is None else names & found
    return sorted(names or ())


def _sections(path: Path) -> list[str]:
    import yaml

    with open(path, encoding='utf-8') as f:
        data = yaml.safe_load(f) or {}
    return [str(k) for k in data] if isinstance(data, dict) else []


def preset_nodes(preset: str) -> list[str]:
    """Return the nodes of installed ``preset``: its files' sections, in start order.

    ValueError naming a section that is no node bringup knows.
    """
    named = []
    for package in dict.fromkeys(p for p, _ in KNOWN_NODES):
        named += _sections(installed_config(package) / f'{preset}.yaml')
    unknown = sorted(set(named) - set(_PACKAGE))
    if unknown:
        msg = (f'preset {preset!r} has sections for unknown nodes {unknown} (known: '
               f'{", ".join(_PACKAGE)})')
        raise ValueError(msg)
    return [name for _, name in KNOWN_NODES if name in named]


def layout(spec: str, record: bool, nodes: Sequence[str] | None = None) -> list[list[str]]:
    """Return the processes of ``--processes spec``: lists of members (nodes, 'recorder').

    ``nodes``: the preset's (default: the one-joint presets' four, :data:`NODES`).
    ValueError naming what is wrong (an unknown or repeated node, a node left out, the
    recorder without recording).
    """
    nodes = [name for _, name in NODES] if nodes is None else list(nodes)
    members = nodes + ([RECORDER] if record else [])
    if spec == 'one':
        return [members]
    if spec == 'each':
        return [[RECORDER]] * record + [[n] for n in nodes]
    groups = [[m.strip() for m in part.split(',') if m.strip()] for part in spec.split('/')]
    seen = [m for g in groups for m in g]
    for m in seen:
        if m not in members:
            why = 'without --record' if m == RECORDER else f'(nodes: {", ".join(members)})'
            msg = f'--processes {spec}: unknown member {m!r} {why}'
            raise ValueError(msg)
    repeated = sorted({m for m in seen if seen.count(m) > 1})
    missing = [m for m in members if m not in seen]
    if repeated or missing or not all(groups):
        what = (f'{", ".join(repeated)} twice' if repeated else
                f'{", ".join(missing)} in no process' if missing else 'an empty process')
        msg = f'--processes {spec}: {what}'
        raise ValueError(msg)
    return groups


def _process_name(members: Sequence[str], every: int) -> str:
    if len(members) == 1:
        return members[0]
    nodes = [m for m in members if m != RECORDER]
    return 'all' if len(nodes) == every else '+'.join(members)


def _interface(preset_file: Path) -> str:
    import yaml

    with open(preset_file, encoding='utf-8') as f:
        data = yaml.safe_load(f) or {}
    params = (data.get('actuator') or {}).get('ros__parameters') or {}
    return str(params.get('interface', 'mrfob'))


class Bringup:
    """A preset's nodes (and optionally the recorder), in the processes of ``processes``.

    Parameters
    ----------
    preset : name of the installed preset of mrfob_sim and mrfob_control.
    timing : ``realtime`` (wall-clock timers) or ``lockstep`` (simulation time, exact).
    record : bag directory for the recorder; None: no recorder.
    duration : lockstep only: the plant ends the run at this simulation time [s].
    output : receives every line of every process, prefixed ``[name] ``, and the bringup's
        own lines (default: printed on stdout).
    node_args : extra ``--ros-args`` arguments per node or ``recorder`` (e.g.
        ``{'reference': ['-p', 'rate_hz:=100.0']}``), appended after the preset's.
    env : the processes' environment (default: this process's).
    processes : ``one``, ``each`` or groups (see :func:`layout`).

    Use as ``with Bringup(...) as b: b.wait_ready(); ...``; leaving the block stops
    everything.
    """

    def __init__(self, preset: str = 'validation', *, timing: str = 'realtime',
                 record: Path | str | None = None, duration: float | None = None,
                 output: Callable[[str], None] | None = None,
                 node_args: Mapping[str, Sequence[str]] | None = None,
                 env: Mapping[str, str] | None = None, processes: str = 'one') -> None:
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
        self.nodes = preset_nodes(preset)
        unknown = set(node_args or {}) - set(self.nodes) - {RECORDER}
        if unknown:
            msg = f'node_args for unknown processes {sorted(unknown)}'
            raise ValueError(msg)
        self.preset = preset
        self.timing = timing
        self.record = None if record is None else Path(record)
        self.duration = duration
        self.plant = next(n for n in reversed(self.nodes) if n in PLANTS) \
            if any(n in PLANTS for n in self.nodes) else None
        self.groups = {_process_name(g, len(self.nodes)): g
                       for g in layout(processes, self.record is not None, self.nodes)}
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
        self._tmp: Path | None = None  # node-specific parameter files of composed processes
        self._warned = False
        self._stopped = False
        self._graph = None  # (context, node) of the graph probe (several processes only)

    # ---------------------------------------------------------------- commands
    @property
    def node_names(self) -> list[str]:
        """The nodes' names, in start order."""
        return list(self.nodes)

    def _preset(self, package: str) -> Path:
        return installed_config(package) / f'{self.preset}.yaml'

    def commands(self) -> dict[str, list[str]]:
        """Return {process name: command line} in start order (the plant's last)."""
        ros2 = shutil.which('ros2', path=self.env.get('PATH'))
        if ros2 is None:
            msg = 'no ros2 command on PATH (run through scripts/in_env)'
            raise BringupError(msg)
        lockstep = self.timing == 'lockstep'
        order = sorted(self.groups, key=lambda name: (self.plant in self.groups[name],
                                                      RECORDER not in self.groups[name]))
        cmds = {}
        for name in order:
            members = self.groups[name]
            if members == [RECORDER]:
                cmd = [ros2, 'run', 'mrfob_tools', 'record', '-o', str(self.record)]
                extra = (['-p', 'use_sim_time:=true'] if lockstep else []) \
                    + self.node_args.get(RECORDER, [])
                cmds[name] = cmd + (['--ros-args', *extra] if extra else [])
            elif len(members) == 1:
                node = members[0]
                args = ['--params-file', str(self._preset(_PACKAGE[node]))]
                if lockstep:
                    args += ['-p', 'timing:=lockstep']
                    if node in _SIM_TIME:
                        args += ['-p', 'use_sim_time:=true']
                    if node == self.plant:
                        args += self._lockstep_plant_args(members)
                cmds[name] = [ros2, 'run', _PACKAGE[node], node, '--ros-args', *args,
                              *self.node_args.get(node, [])]
            else:
                cmds[name] = self._compose_command(ros2, members)
        return cmds

    def _compose_command(self, ros2: str, members: Sequence[str]) -> list[str]:
        nodes = [m for m in members if m != RECORDER]
        cmd = [ros2, 'run', 'mrfob_tools', 'compose', *nodes]
        if RECORDER in members:
            cmd += ['--record', str(self.record)]
        args = []
        for package in dict.fromkeys(_PACKAGE[n] for n in nodes):
            args += ['--params-file', str(self._preset(package))]
        if self.timing == 'lockstep':
            args += ['-p', 'timing:=lockstep']
        # Node-specific additions (rcl's -p is for every node of the process): a parameter
        # file of the process's own, and remaps as <node>:<from>:=<to>.
        own: dict[str, dict[str, str]] = {}
        for node in nodes:
            extra = list(self.node_args.get(node, []))
            if node == self.plant and self.timing == 'lockstep':
                extra = self._lockstep_plant_args(members) + extra
            while extra:
                flag, value = extra.pop(0), extra.pop(0) if extra else ''
                if flag in ('-p', '--param') and ':=' in value:
                    key, _, text = value.partition(':=')
                    own.setdefault(node, {})[key] = text
                elif flag in ('-r', '--remap'):
                    args += ['-r', f'{node}:{value}']
                else:
                    msg = (f'node_args of {node}: {flag} {value} cannot be given to one node '
                           'of a composed process (only -p NAME:=VALUE and -r FROM:=TO)')
                    raise BringupError(msg)
        if own:
            if self._tmp is None:
                self._tmp = Path(tempfile.mkdtemp(prefix='mrfob-bringup-'))
            path = self._tmp / f'{"_".join(nodes)}.yaml'
            path.write_text(''.join(
                f'{node}:\n  ros__parameters:\n'
                + ''.join(f'    {k}: {v}\n' for k, v in kv.items())
                for node, kv in own.items()), encoding='utf-8')
            args += ['--params-file', str(path)]
        return cmd + ['--ros-args', *args]

    def _lockstep_plant_args(self, group: Sequence[str]) -> list[str]:
        args = []
        if self.duration is not None:
            args += ['-p', f'duration:={float(self.duration)!r}']
        # The plant's first step waits for the readers of its state that live in other
        # processes (a composed process's own are subscribed before it spins), and a start
        # delay lets their other subscriptions (the recorder's /clock and ground truth) match.
        readers = [n for n in ('controller', 'outer_loop') if n in self.nodes] + \
            ([RECORDER] if self.record is not None else [])
        if self.plant == 'actuator' and 'environment' in self.nodes and \
                'environment' not in group and \
                _interface(self._preset('mrfob_sim')) == 'mrfob':
            readers.append('environment')  # apart: the coupling over topics
        if any(r not in group for r in readers):
            args += ['-p', f'wait_for_subscribers:={len(readers)}', '-p', 'start_delay:=0.5']
        return args

    # ---------------------------------------------------------------- running
    def say(self, line: str) -> None:
        """Send one line to the output (between whole lines of the processes)."""
        with self._lock:
            self._output(line)

    def _ready_marks(self, name: str) -> tuple[str, ...]:
        members = self.groups[name]
        if members == [RECORDER]:
            return ('recording to ',)
        if len(members) > 1:
            return ('compose: ',)
        return (f'[{members[0]}]: ready: ',)

    def _pump(self, name: str, stream) -> None:
        last = self._last[name]
        marks = self._ready_marks(name)
        for raw in iter(stream.readline, ''):
            line = raw.rstrip('\n')
            last.append(line)
            if any(m in line for m in marks):
                self._ready.add(name)
            self.say(f'[{name}] {line}')
        stream.close()

    def start(self) -> None:
        """Start the processes, each leading its own process group.

        In lockstep the process with the plant, which starts the run, is held back:
        :meth:`wait_ready` starts it once the others are up, so that the bag holds every
        step from t = 0.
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
                if self.plant in self.groups[name] and self.timing == 'lockstep' and \
                        len(self._pending) > 1:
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
        return self.plant in self.groups[name] and status == 0 and self.duration is not None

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
        missing = [n for n in self.processes if n not in self._ready and
                   not self._finished(n, self.processes[n].poll())]
        if len(self.groups) == 1 or missing:
            # One process: its ready line says that every node is built and that its
            # recorder subscribed to their topics (no graph needed, nor rclpy here).
            return missing
        node = self._graph_node()
        seen = [n for n, ns in node.get_node_names_and_namespaces() if ns == '/']
        for name, p in self.processes.items():
            for member in self.groups[name]:
                in_graph = (_RECORDER_NODE if member == RECORDER else member) in seen
                # A short lockstep run may be over before the graph is looked at.
                if not (in_graph or self._finished(name, p.poll())):
                    missing.append(member)
        if any(RECORDER in self.groups[n] for n in self.processes) and not missing:
            # The recorder subscribes to a topic once it sees its publisher (every 0.5 s).
            for topic, types in node.get_topic_names_and_types():
                if not (types[0].startswith('mrfob_interfaces/') or topic == '/parameter_events'):
                    continue
                if node.get_publishers_info_by_topic(topic) and not any(
                        i.node_name == _RECORDER_NODE
                        for i in node.get_subscriptions_info_by_topic(topic)):
                    missing.append(f'{RECORDER} ({topic})')
        names = {m if m != RECORDER else _RECORDER_NODE for g in self.groups.values() for m in g}
        doubles = sorted({n for n in seen if seen.count(n) > 1} & names)
        if doubles and not self._warned:
            self._warned = True
            self.say(f'bringup: warning: more than one node named {", ".join(doubles)} in '
                     f'ROS_DOMAIN_ID={self.env.get("ROS_DOMAIN_ID", "0")}: another system runs '
                     'in this domain')
        return missing

    def wait_ready(self, timeout: float = 60.0, *, cancel: Callable[[], bool] | None = None,
                   poll: float = 0.1) -> bool:
        """Return True once every node (and the recorder) is up.

        Up: its ready line printed (a node's ``ready: ...`` log line, a composed process's
        ``compose: ...`` line, the recorder's ``recording to DIR``), so that the controller is
        configured; with several processes also in the ROS graph and the recorder subscribed
        to every mrfob topic that has a publisher. In lockstep the process with the plant
        is started once the others are up. Returns False if ``cancel()`` becomes true first.
        Raises BringupError when a process ends before (naming it, with its last lines) or
        when ``timeout`` [s] passes first (naming what is not up).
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
        n = len(self.groups)
        return (f'bringup: {len(self.nodes)} nodes up in {n} process{"es" if n > 1 else ""} '
                f'({self.timing}, preset {self.preset}), {what}; Ctrl-C to stop')

    def watch(self, until: Callable[[], bool], poll: float = 0.05) -> None:
        """Block until ``until()`` is true or a process ends.

        A lockstep plant that ends with status 0 after ``duration`` ends the run normally;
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
        with_recorder = [p for n, p in self.processes.items() if RECORDER in self.groups[n]]
        stop_groups([p for p in self.processes.values() if p not in with_recorder],
                    grace=grace)
        stop_groups(with_recorder, grace=grace)
        for reader in self._readers:
            reader.join(timeout=5.0)
        if self._graph is not None:
            import rclpy

            context, node = self._graph
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            self._graph = None
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> Bringup:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _parser(presets: Sequence[str]) -> CommandParser:
    p = CommandParser(prog='bringup', description="Start a preset's nodes (actuator, "
                      'environment, controller and reference; arm, outer_loop and controller '
                      'for the arm) and the recorder, as a launch file would; Ctrl-C stops them '
                      'all.')
    p.add_argument('--preset', default='validation', choices=presets,
                   help='installed parameter preset of mrfob_sim and mrfob_control')
    p.add_argument('--timing', default='realtime', choices=('realtime', 'lockstep'),
                   help='realtime: wall-clock timers; lockstep: simulation time, exact')
    p.add_argument('--record', type=Path, default=None, metavar='DIR',
                   help='record every mrfob topic into this new bag directory')
    p.add_argument('--duration', type=float, default=None, metavar='S',
                   help='stop after S seconds: wall time in real time, simulation time in '
                        'lockstep (default: until Ctrl-C)')
    p.add_argument('--processes', default='one', metavar='LAYOUT',
                   help='one: every node (and the recorder) in one process; each: one process '
                        'per node; or groups such as actuator,environment,reference,recorder/'
                        'controller (processes separated by /)')
    p.add_argument('--timeout', type=float, default=60.0, metavar='S',
                   help='give up when the nodes are not all up after S seconds')
    p.add_argument('-p', '--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                   help="set a parameter of one node over the preset's, e.g. "
                        'actuator:command_timeout:=0.05 (repeatable)')
    return p


def node_params(items: Sequence[str], nodes: Sequence[str]) -> dict[str, list[str]]:
    """``['actuator:command_timeout:=0.05']`` -> ``{'actuator': ['-p', 'command_timeout:=0.05']}``.

    The node-specific form of rcl's ``--ros-args -p`` (``NODE:NAME:=VALUE``, as a
    node-specific remap is written); ValueError naming the item when it is not that or the
    node is not one of ``nodes``.
    """
    out: dict[str, list[str]] = {}
    for item in items:
        node, sep, assignment = item.partition(':')
        name, eq, _ = assignment.partition(':=')
        if not (sep and eq and node and name):
            msg = f'--param {item!r} is not NODE:NAME:=VALUE (e.g. actuator:command_timeout:=0.05)'
            raise ValueError(msg)
        if node not in nodes:
            msg = f'--param {item!r}: no node {node!r} in this preset ({", ".join(nodes)})'
            raise ValueError(msg)
        out.setdefault(node, []).extend(['-p', assignment])
    return out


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
    try:
        bringup = Bringup(opts.preset, timing=opts.timing, record=opts.record,
                          duration=opts.duration if lockstep else None,
                          processes=opts.processes,
                          node_args=node_params(opts.param, preset_nodes(opts.preset)))
    except ValueError as exc:
        return report_error('bringup', exc, 2)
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
