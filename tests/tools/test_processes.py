"""Stopping process groups (mrfob_tools.processes), with real child processes."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

from mrfob_tools.processes import clean_dead_dds_segments, signal_group, start_group, stop_groups
import pytest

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
    p = start_group([sys.executable, '-c', _FAMILY, mode], stdout=subprocess.PIPE, text=True)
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


def test_start_group_leads_a_new_group_that_one_signal_stops():
    """The child leads its own session and group, the grandchild is in it; SIGTERM ends both."""
    p, grandchild = _start('default')
    try:
        assert os.getsid(p.pid) == p.pid and os.getpgid(p.pid) == p.pid
        assert os.getpgid(p.pid) != os.getpgrp()  # not the test's group: Ctrl-C stays here
        assert os.getpgid(grandchild) == p.pid
        signal_group(p, signal.SIGTERM)
        assert p.wait(timeout=10.0) == -signal.SIGTERM
        assert _all_gone([grandchild])
    finally:
        stop_groups([p], grace=1.0, sig=signal.SIGKILL)


def test_start_group_sends_output_to_a_log_and_refuses_one_string(tmp_path):
    """log=path gets stdout and stderr; a command given as one string raises TypeError."""
    log = tmp_path / 'out.log'
    script = 'import sys; print("out"); print("err", file=sys.stderr)'
    p = start_group([sys.executable, '-c', script], log=log)
    assert p.wait(timeout=30.0) == 0
    assert sorted(log.read_text().split()) == ['err', 'out']
    with pytest.raises(TypeError, match='not one string'):
        start_group('sleep 1')


@pytest.mark.serial  # a bound on the stop time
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
    p = start_group([sys.executable, '-c', 'pass'])
    p.wait()
    stop_groups([p], grace=1.0)
    assert p.returncode == 0


def _segments() -> set[str]:
    """Fast DDS shared-memory segments (one per participant; port files are shared)."""
    return {p for p in os.listdir('/dev/shm') if re.fullmatch(r'fastrtps_[0-9a-f]{16}', p)}


def test_dead_dds_segments_are_cleaned_and_live_ones_kept():
    """A SIGKILLed participant's segment goes; a live participant's stays."""
    script = ('import rclpy, sys, time\nrclpy.init()\nn = rclpy.create_node(sys.argv[1])\n'
              'print("up", flush=True)\ntime.sleep(60)\n')
    procs, mine = [], []
    try:
        for name in ('dead', 'live'):
            before = _segments()
            procs.append(start_group([sys.executable, '-c', script, name], text=True,
                                     stdout=subprocess.PIPE))
            assert procs[-1].stdout.readline() == 'up\n'
            # Its own segment is one it maps and that was not there before it started: it
            # also maps the segments of the other participants it writes to (the earlier
            # one here, and those of other runs on the machine).
            with open(f'/proc/{procs[-1].pid}/maps') as f:
                maps = f.read()
            mine.append({seg for seg in _segments() - before if f'/dev/shm/{seg}' in maps})
            assert len(mine[-1]) == 1
        procs[0].kill()
        procs[0].wait()
        time.sleep(0.6)  # a lock younger than 0.5 s is left alone (a participant being made)
        assert clean_dead_dds_segments()
        assert not mine[0] & _segments() and mine[1] <= _segments()
        procs[1].kill()
        procs[1].wait()
        time.sleep(0.6)
        clean_dead_dds_segments()
        assert not mine[1] & _segments()
    finally:
        stop_groups(procs, grace=1.0, sig=signal.SIGKILL)
