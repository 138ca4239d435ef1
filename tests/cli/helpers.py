"""Helpers for running the ``ros2`` command in tests."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable

REFERENCE_PACKAGE = 'mrfob_control'
# Generous node wait [s] for a loaded 2-core machine; the command returns as soon as it is found.
NODE_TIMEOUT = '10'


def run_ros2(ros2_exe: str, env: dict[str, str], *args: str,
             timeout: float = 60.0) -> subprocess.CompletedProcess:
    """Run ``ros2 <args>`` to completion and capture its text output."""
    return subprocess.run(
        [ros2_exe, *args], env=env, capture_output=True, text=True, timeout=timeout)


def wait_until(condition: Callable[[], bool], timeout: float, period: float = 0.05) -> bool:
    """Poll ``condition`` until it is true or ``timeout`` seconds have passed."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(period)
    return condition()


def run_beside(ros, ros2_exe: str, env: dict[str, str], *args: str,
               timeout: float = 30.0) -> tuple[int, str, str]:
    """``ros2 <args>`` as a subprocess while ``ros`` spins its nodes; (rc, stdout, stderr).

    The subprocess runs in its own session; if it has not exited after ``timeout`` [s] its
    group is killed and the status is that of the kill (-9).
    """
    process = subprocess.Popen([ros2_exe, *args], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    ros.spin_until(lambda: process.poll() is not None, timeout=timeout)
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    out, err = process.communicate()
    return process.returncode, out, err
