"""Stopping process groups (mrfob_tools.processes), with real child processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from mrfob_tools.processes import stop_groups

# A parent that starts a grandchild in its own group, then waits; the ignoring variant
# ignores SIGINT (both do, as the grandchild inherits the disposition).
_FAMILY = """
import signal, subprocess, sys, time
if sys.argv[1] == 'ignore':
    signal.signal(signal.SIGINT, signal.SIG_IGN)
child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])
print(child.pid, flush=True)
time.sleep(60)
"""


def _start(mode: str) -> tuple[subprocess.Popen, int]:
    p = subprocess.Popen([sys.executable, '-c', _FAMILY, mode], stdout=subprocess.PIPE,
                         text=True, start_new_session=True)
    return p, int(p.stdout.readline())


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie (exited, not yet reaped by its dead parent's reaper) counts as gone.
    with open(f'/proc/{pid}/stat') as f:
        return f.read().split(')')[-1].split()[0] != 'Z'


def _all_gone(pids: list[int], timeout: float = 5.0) -> bool:
    """Wait until none of ``pids`` runs (grandchildren are reaped by init, not by us)."""
    deadline = time.monotonic() + timeout
    while any(_alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not any(_alive(pid) for pid in pids)


def test_sigint_stops_the_whole_group_at_once():
    """SIGINT reaches parent and grandchild; both gone well inside the grace time."""
    procs = [_start('default') for _ in range(2)]
    t0 = time.monotonic()
    stop_groups([p for p, _ in procs], grace=10.0)
    assert time.monotonic() - t0 < 5.0
    assert all(p.returncode == -signal.SIGINT for p, _ in procs)
    assert _all_gone([c for _, c in procs])


def test_groups_ignoring_sigint_are_killed_after_one_shared_grace():
    """Two groups ignoring SIGINT: SIGKILLed after one grace of 1 s in all, not 1 s each."""
    procs = [_start('ignore') for _ in range(2)]
    t0 = time.monotonic()
    stop_groups([p for p, _ in procs], grace=1.0)
    elapsed = time.monotonic() - t0
    assert 1.0 <= elapsed < 2.0  # a grace per process would take 2 s at least
    assert all(p.returncode == -signal.SIGKILL for p, _ in procs)
    assert _all_gone([c for _, c in procs])


def test_a_process_already_gone_is_fine():
    """A group that exited (and was reaped) before the stop raises nothing."""
    p = subprocess.Popen([sys.executable, '-c', 'pass'], start_new_session=True)
    p.wait()
    stop_groups([p], grace=1.0)
    assert p.returncode == 0
