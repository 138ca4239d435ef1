"""Starting and stopping `ros2 run` processes that lead their own process group (plain os).

Every tool and test that starts nodes as ``ros2 run`` subprocesses starts them with
:func:`start_group`, i.e. ``start_new_session=True``: a signal to the group then reaches the
node itself, not only the ``ros2 run`` wrapper (which would forward SIGINT once, but not
SIGKILL). :func:`signal_group` and :func:`stop_groups` send those signals. :class:`CpuHogs`
is the load of the fault tests and the benchmarks ("beside two CPU hogs").
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import IO

from mrfob_control.ros.transport import reclaim_dead_segments

__all__ = ['CpuHogs', 'clean_dead_dds_segments', 'process_tree', 'rss_mb', 'signal_group',
           'start_group', 'stop_groups', 'tree_cpu_seconds']


def start_group(cmd: Sequence[str], *, log: Path | str | IO | None = None,
                env: Mapping[str, str] | None = None, **popen_kwargs) -> subprocess.Popen:
    """Start ``cmd`` as the leader of a new session and process group; return its Popen.

    Parameters
    ----------
    cmd : the program and its arguments (a list: never one string for a shell).
    log : a file path (created or truncated) or an open file that gets the process's stdout
        and stderr; None leaves them to ``popen_kwargs`` (default: this process's).
    env : the whole environment of the process; None: this process's.
    popen_kwargs : other :class:`subprocess.Popen` arguments (stdout, stderr, text, cwd, ...).
    """
    if isinstance(cmd, (str, bytes)):
        msg = f'cmd = {cmd!r} must be a sequence of arguments, not one string'
        raise TypeError(msg)
    if 'start_new_session' in popen_kwargs:
        msg = 'start_group always starts a new session; do not pass start_new_session'
        raise TypeError(msg)
    if log is not None and {'stdout', 'stderr'} & popen_kwargs.keys():
        msg = 'give either log or stdout/stderr, not both'
        raise TypeError(msg)
    kwargs = {'env': None if env is None else dict(env), 'start_new_session': True,
              **popen_kwargs}
    if log is None or hasattr(log, 'write'):
        if log is not None:
            kwargs.update(stdout=log, stderr=subprocess.STDOUT)
        return subprocess.Popen(list(cmd), **kwargs)
    # A path: the child keeps its own descriptor, so the parent's copy is closed right away.
    with open(log, 'w', encoding='utf-8') as fh:
        return subprocess.Popen(list(cmd), stdout=fh, stderr=subprocess.STDOUT, **kwargs)


def signal_group(process: subprocess.Popen, sig: int) -> None:
    """Send ``sig`` to the process group led by ``process``; a group already gone is fine."""
    try:
        os.killpg(process.pid, sig)
    except ProcessLookupError:
        pass


def stop_groups(processes: Iterable[subprocess.Popen], grace: float = 10.0,
                sig: int | None = signal.SIGINT) -> None:
    """Send ``sig`` to every running group, then SIGKILL the groups alive after ``grace`` [s].

    One deadline for all of them (not ``grace`` per process); every process is reaped.
    ``sig=None`` only waits (for processes already told to stop).
    """
    processes = list(processes)
    for p in processes:
        if sig is not None and p.poll() is None:
            signal_group(p, sig)
    deadline = time.monotonic() + grace
    for p in processes:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            signal_group(p, signal.SIGKILL)
            p.wait()


def clean_dead_dds_segments() -> bool:
    """Remove the Fast DDS shared-memory files of dead processes; return True (it ran).

    A SIGKILLed node leaves its segment and port files in /dev/shm (66 segments and 26 ports
    after a day of test runs here), and the stalls and lost service responses seen in the
    tests came after such kills. :func:`mrfob_control.ros.transport.reclaim_dead_segments`
    removes only what no live process holds, so it is safe beside running nodes; every node
    start runs it too. Kept for the tools and tests that clean between their own runs.
    """
    reclaim_dead_segments()
    return True


def _stat(pid: int) -> list[str] | None:
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b')', 1)[1].decode().split()
    except (OSError, IndexError):
        return None


def process_tree(root: int) -> list[int]:
    """Return ``root`` and every live descendant process of it (from /proc)."""
    parent = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            fields = _stat(int(entry))
            if fields is not None:
                parent[int(entry)] = int(fields[1])
    out, frontier = [root], {root}
    while frontier:
        kids = {p for p, pp in parent.items() if pp in frontier and p not in out}
        out += sorted(kids)
        frontier = kids
    return out


def tree_cpu_seconds(pids: Iterable[int]) -> float:
    """User + system CPU time [s] the processes used so far (gone ones count 0)."""
    tick = os.sysconf('SC_CLK_TCK')
    total = 0
    for pid in pids:
        fields = _stat(pid)
        if fields is not None:
            total += int(fields[11]) + int(fields[12])
    return total / tick


def rss_mb(pids: Iterable[int]) -> float:
    """Resident set size summed over the processes [MB] (gone ones count 0)."""
    total = 0
    for pid in pids:
        try:
            with open(f'/proc/{pid}/status') as f:
                total += next((int(line.split()[1]) for line in f
                               if line.startswith('VmRSS:')), 0)
        except OSError:
            pass
    return total / 1024.0


_HOG = 'import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end:\n    pass\n'


class CpuHogs:
    """``n`` busy-loop processes, each bounded to ``seconds`` by itself and killed on exit."""

    def __init__(self, n: int = 2, seconds: float = 60.0) -> None:
        self.n, self.seconds = n, seconds
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> CpuHogs:
        code = _HOG.format(seconds=self.seconds)
        self.procs = [subprocess.Popen([sys.executable, '-S', '-c', code],
                                       env={'PATH': os.environ.get('PATH', '')})
                      for _ in range(self.n)]
        return self

    def cpu_seconds(self) -> list[float]:
        """CPU time [s] each hog has used so far (from /proc), to show that they ran."""
        out = []
        tick = os.sysconf('SC_CLK_TCK')
        for p in self.procs:
            try:
                with open(f'/proc/{p.pid}/stat') as f:
                    fields = f.read().rsplit(')', 1)[1].split()
                out.append((int(fields[11]) + int(fields[12])) / tick)
            except (FileNotFoundError, ProcessLookupError):
                out.append(float('nan'))
        return out

    def __exit__(self, *exc) -> None:
        for p in self.procs:
            p.kill()
        for p in self.procs:
            p.wait(timeout=10)
