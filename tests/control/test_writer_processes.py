"""The death test of mrfob_control.ros.writers: a SIGKILLed writer is dead when kill() returns.

The process becomes a zombie only once all its threads have run their exit (0.2-25 ms for a
node here), while the fail-safe must cut at the next tick: a pending SIGKILL already counts.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

from mrfob_control.ros.writers import _alive
import pytest

# A writer-like process: a main thread and 16 more, all asleep (a node has its DDS threads).
_THREADS = """
import threading, time
for _ in range(16):
    threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
print('up', flush=True)
time.sleep(60)
"""


def test_a_live_process_is_alive_and_a_missing_one_is_not():
    """The test process is alive; a pid that was reaped is not."""
    assert _alive(os.getpid())
    p = subprocess.Popen([sys.executable, '-c', 'pass'])
    p.wait()
    assert not _alive(p.pid)


@pytest.mark.parametrize('trial', range(5))
def test_a_sigkilled_process_is_dead_as_soon_as_kill_returns(trial):
    """Read right after kill(): dead, though its threads may not have exited yet."""
    p = subprocess.Popen([sys.executable, '-c', _THREADS], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline() == 'up\n'
        assert _alive(p.pid)
        os.kill(p.pid, signal.SIGKILL)
        assert not _alive(p.pid)
    finally:
        p.kill()
        p.wait()


def test_a_stopped_process_is_alive():
    """SIGSTOP (what a starved writer looks like) is no death: the timeouts handle it."""
    p = subprocess.Popen([sys.executable, '-c', _THREADS], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline() == 'up\n'
        os.kill(p.pid, signal.SIGSTOP)
        assert _alive(p.pid)
    finally:
        p.kill()
        p.wait()
