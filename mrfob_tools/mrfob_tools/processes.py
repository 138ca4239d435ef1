"""Stopping `ros2 run` processes that lead their own process group (plain os, no ROS).

Every tool and test that starts nodes as ``ros2 run`` subprocesses starts them with
``start_new_session=True``: a signal to the group then reaches the node itself, not only the
``ros2 run`` wrapper (which would forward SIGINT once, but not SIGKILL).
"""

from __future__ import annotations

from collections.abc import Iterable
import os
import shutil
import signal
import subprocess
import time

__all__ = ['clean_dead_dds_segments', 'signal_group', 'stop_groups']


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
    """Remove the Fast DDS shared-memory files of dead processes (``fastdds shm clean``).

    A SIGKILLed node leaves its segment and port files in /dev/shm (66 segments and 26 ports
    after a day of test runs here), and the stalls and lost service responses seen in the
    tests came after such kills. The tool removes only what no live process holds, so it is
    safe beside running nodes. Returns whether it ran (False: no ``fastdds`` command, or it
    did not finish within 60 s; a clean-up must never be what stops a run).
    """
    exe = shutil.which('fastdds')
    if exe is None:
        return False
    try:
        subprocess.run([exe, 'shm', 'clean'], capture_output=True, timeout=60, check=False)
    except subprocess.TimeoutExpired:
        return False
    return True
