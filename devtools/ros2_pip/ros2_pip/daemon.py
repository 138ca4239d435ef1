"""The graph daemon: a background process that keeps a discovered view of the ROS graph.

A command of its own pays for the ROS libraries (0.2-0.6 s), a DDS participant (0.2-0.5 s),
discovery (up to the running nodes' next announcement, every 3 s) and the matching of its
service clients (0.25-0.4 s) before a 5 ms service call (``benchmarks/bench_cli.py
--phases``). The daemon pays once: the graph verbs send it their questions (the ops of
``ros2_pip.ops``) over a Unix socket, one JSON line each way, and it answers from its view,
whose service clients stay matched.

- One daemon per user and ROS environment: the socket's name is a hash of the variables
  that decide what a participant sees (``ROS_*``, ``RMW_*`` and the middlewares' own), of
  the interpreter and of this package's files, so that a changed stand-in never talks to
  an old daemon.
- The first command starts it (``python -m ros2_pip.daemon SOCKET``, detached from the
  command's session and output) under a lock, so that two commands start one daemon.
- It stops after :data:`IDLE_TIMEOUT` without a question, on ``ros2 daemon stop``, on
  SIGTERM or SIGINT, and when its socket file is removed or replaced.

``ros2 daemon start|stop|status`` print ros2cli's lines for the same verbs.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import stat
import sys
import threading
import time
import zlib

from ros2_pip.errors import GraphError
from ros2_pip.graph import Graph
from ros2_pip.options import Verb

__all__ = ['IDLE_TIMEOUT', 'VERBS', 'DaemonGraph', 'connect', 'serve', 'socket_path']

IDLE_TIMEOUT = 600.0  # [s] without a question the daemon ends
START_TIMEOUT = 10.0  # [s] a command waits this long for a daemon it started to answer
ANSWER_TIMEOUT = 60.0  # [s] every op bounds its own waits well below this
ACCEPT_PERIOD = 0.2  # [s] how often the daemon looks at its stop conditions
# Environment variables that change what a participant sees, by prefix.
ENVIRONMENT = ('ROS_', 'RMW_', 'FASTRTPS_', 'FASTDDS_', 'CYCLONEDDS_', 'ZENOH_')
# The daemon's participant announces itself every 0.5 s instead of Fast DDS's 3 s: a node
# that starts misses the daemon's first answer in a part of the runs (ros2_pip.view) and
# meets it at its next announcement, so a new node is seen sooner (`bench_cli.py` prints
# the delay). Used only when the user has no profile file of their own.
ANNOUNCE_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="ros2_pip_daemon" is_default_profile="true">
    <rtps><builtin><discovery_config>
      <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
    </discovery_config></builtin></rtps>
  </participant>
</profiles>
"""


# --------------------------------------------------------------------------- where


def _runtime_dir() -> str | None:
    """Return a directory only this user can write, for the sockets; None if there is none."""
    base = os.environ.get('XDG_RUNTIME_DIR')
    if base and os.path.isdir(base):
        folder = os.path.join(base, 'ros2_pip')
    else:
        folder = os.path.join(os.environ.get('TMPDIR', '/tmp'), f'ros2_pip-{os.getuid()}')
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        info = os.lstat(folder)
    except OSError:
        return None
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid():
        return None  # someone else's (or a link): do not put a socket there
    return folder


def _fingerprint() -> str:
    parts = [sys.executable]
    package = os.path.dirname(os.path.abspath(__file__))
    for name in sorted(os.listdir(package)):
        if name.endswith('.py'):
            info = os.stat(os.path.join(package, name))
            parts.append(f'{name} {info.st_size} {info.st_mtime_ns}')
    parts += [f'{k}={os.environ[k]}' for k in sorted(os.environ) if k.startswith(ENVIRONMENT)]
    text = '\n'.join(parts).encode()
    # a name, not a secret: two CRCs of the text (zlib loads in a fraction of hashlib's time)
    return f'{zlib.crc32(text):08x}{zlib.crc32(text[::-1]):08x}'


def socket_path() -> str | None:
    """Return the socket of this environment's daemon (it may not exist); None without a place."""
    folder = _runtime_dir()
    return None if folder is None else os.path.join(folder, f'{_fingerprint()}.sock')


# --------------------------------------------------------------------------- the client side


class DaemonGraph(Graph):
    """The graph of a running daemon, reached over its socket."""

    def __init__(self, sock: socket.socket) -> None:
        self._sock = sock
        self._stream = sock.makefile('rwb')

    def call(self, op: str, **arguments):  # noqa: D102
        try:
            self._stream.write(json.dumps({'op': op, 'args': arguments}).encode() + b'\n')
            self._stream.flush()
            line = self._stream.readline()
        except TimeoutError:
            raise GraphError(f'The graph daemon did not answer within {ANSWER_TIMEOUT:g} s '
                             '(`ros2 daemon stop`, or --no-daemon)') from None
        except OSError as error:
            line = b''
            reason = error
        else:
            reason = 'it closed the connection'
        if not line:
            raise GraphError(f'The graph daemon went away ({reason}): run the command again')
        answer = json.loads(line)
        if 'error' in answer:
            raise GraphError(answer['error'])
        return answer['result']

    def close(self) -> None:  # noqa: D102
        with contextlib.suppress(OSError):
            self._stream.close()
            self._sock.close()


def _try_connect(path: str) -> socket.socket | None:
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.settimeout(2.0)
    try:
        sock.connect(path)
    except OSError:  # no daemon, or a dead one's socket file
        sock.close()
        return None
    sock.settimeout(ANSWER_TIMEOUT)
    return sock


def _spawn(path: str) -> int | None:
    """Start a daemon for ``path``, detached (its parent ends at once); its pid, or None."""
    import subprocess

    command = [sys.executable, '-m', 'ros2_pip.daemon', path]
    # Without the wheels' guard the daemon's interpreter sets its own library path up.
    env = {k: v for k, v in os.environ.items() if k != '_ROS_WHEELS_BOOTSTRAP_COMPLETE'}
    profiles = {'FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'} & set(env)
    if not profiles and env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') == 'rmw_fastrtps_cpp':
        profile = os.path.join(os.path.dirname(path), 'daemon_profile.xml')
        with open(profile, 'w', encoding='utf-8') as f:
            f.write(ANNOUNCE_PROFILE)
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = profile
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read_end)
        try:
            with open(os.devnull, 'rb') as null, open(path[:-5] + '.log', 'wb') as log:
                daemon = subprocess.Popen(command, stdin=null, stdout=log, stderr=log, cwd='/',
                                          env=env, start_new_session=True, close_fds=True)
            os.write(write_end, str(daemon.pid).encode())
        finally:
            os._exit(0)
    os.close(write_end)
    with os.fdopen(read_end, 'rb') as answer:
        told = answer.read()
    os.waitpid(pid, 0)
    return int(told) if told else None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def connect(start: bool = True) -> DaemonGraph | None:
    """Return the daemon's graph, starting the daemon when ``start``; None if there is none."""
    path = socket_path()
    if path is None:
        return None
    sock = _try_connect(path)
    if sock is None and start:
        import fcntl

        with open(path[:-5] + '.lock', 'w') as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # another command may be starting it right now
            daemon = None if sock is not None else _spawn(path)
            deadline = time.monotonic() + START_TIMEOUT
            while sock is None and daemon is not None and time.monotonic() < deadline:
                time.sleep(0.02)
                sock = _try_connect(path)
                if sock is None and not _alive(daemon):
                    break  # it failed: its log says why; the command goes on without it
    return None if sock is None else DaemonGraph(sock)


# --------------------------------------------------------------------------- the daemon


class _Activity:
    """When the daemon was last asked something, and whether it is answering now."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._busy = 0
        self._last = time.monotonic()
        self.stop = threading.Event()
        self.failures = 0  # ops that raised something unexpected (their traces are logged)

    @contextlib.contextmanager
    def busy(self):
        with self._lock:
            self._busy += 1
        try:
            yield
        finally:
            with self._lock:
                self._busy -= 1
                self._last = time.monotonic()

    def idle(self) -> float:
        with self._lock:
            return 0.0 if self._busy else time.monotonic() - self._last


def _answer(view, request: dict, activity: _Activity) -> dict:
    from ros2_pip.ops import OPS

    op = request.get('op')
    if op == 'stop':
        activity.stop.set()
        return {'result': os.getpid()}
    if op == 'pid':
        return {'result': os.getpid()}
    if op not in OPS:
        return {'error': f'the graph daemon has no op {op!r}'}
    try:
        return {'result': OPS[op](view, **request.get('args', {}))}
    except GraphError as error:
        return {'error': str(error)}
    except Exception as error:  # noqa: BLE001 (answered and logged: the daemon goes on)
        import traceback

        traceback.print_exc()
        activity.failures += 1
        return {'error': f'the graph daemon failed: {type(error).__name__}: {error}'}


def _serve_connection(view, connection: socket.socket, activity: _Activity) -> None:
    with connection, connection.makefile('rwb') as stream:
        for line in stream:
            with activity.busy():
                try:
                    answer = _answer(view, json.loads(line), activity)
                except ValueError:
                    answer = {'error': 'the graph daemon got a line that is not JSON'}
            try:
                stream.write(json.dumps(answer).encode() + b'\n')
                stream.flush()
            except OSError:  # the command was interrupted: nobody to answer
                return


def _still_ours(path: str, inode: int) -> bool:
    try:
        return os.stat(path).st_ino == inode
    except OSError:
        return False


def serve(path: str) -> None:
    """Run the daemon on socket ``path`` until one of its stop conditions; then exit."""
    from ros2_pip.view import GraphView

    activity = _Activity()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: activity.stop.set())
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    view = GraphView(rediscover=True, signals=False)
    view.spin_in_background()
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)  # a dead daemon's: the command that started this one holds the lock
    server.bind(path)
    os.chmod(path, 0o600)
    server.listen(64)
    server.settimeout(ACCEPT_PERIOD)
    inode = os.stat(path).st_ino
    print(f'graph daemon {os.getpid()} serving {path}', flush=True)
    while not activity.stop.is_set():
        try:
            connection, _ = server.accept()
        except TimeoutError:
            if activity.idle() > IDLE_TIMEOUT or not _still_ours(path, inode):
                break
            continue
        connection.settimeout(None)
        threading.Thread(target=_serve_connection, args=(view, connection, activity),
                         daemon=True).start()
    if _still_ours(path, inode):
        os.unlink(path)
        if not activity.failures:  # the log holds nothing worth keeping
            with contextlib.suppress(OSError):
                os.unlink(path[:-5] + '.log')
    server.close()
    print(f'graph daemon {os.getpid()} stops', flush=True)
    view.close()
    os._exit(0)


# --------------------------------------------------------------------------- ros2 daemon


def _start_main(_args) -> None:
    if connect(start=False) is not None:
        print('The daemon is already running')
        return None
    if connect(start=True) is None:
        return f'The daemon could not be started (its log: {socket_path()[:-5]}.log)'
    print('The daemon has been started')
    return None


def _stop_main(_args) -> None:
    graph = connect(start=False)
    if graph is None:
        print('The daemon is not running')
        return None
    path = socket_path()
    with graph:
        graph.call('stop')
    deadline = time.monotonic() + 5.0
    while os.path.exists(path) and time.monotonic() < deadline:
        time.sleep(0.02)
    print('The daemon has been stopped')
    return None


def _status_main(_args) -> None:
    graph = connect(start=False)
    print('The daemon is not running' if graph is None else 'The daemon is running')
    if graph is not None:
        graph.close()


VERBS = (
    Verb('start', 'Start the daemon unless it runs already', _start_main),
    Verb('status', 'Say whether the daemon runs', _status_main),
    Verb('stop', 'Stop the daemon if it runs', _stop_main),
)


if __name__ == '__main__':
    serve(sys.argv[1])
