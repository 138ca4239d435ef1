"""Helpers of the fault suite: in-process nodes on one executor, `ros2 run` processes, CPU hogs.

Every wait is a condition with a timeout (never a sleep for correctness): the machine has two
cores and other test runs and benchmarks share them.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time

from mrfob_tools.processes import (  # noqa: F401 (CpuHogs: the tests' import point)
    clean_dead_dds_segments,
    CpuHogs,
    start_group,
    stop_groups,
)
import pytest

rclpy = pytest.importorskip('rclpy', reason='fault tests need rclpy (run: make test)')

def ros2() -> str:
    """Path of `ros2` (the stand-in on pip installs); fail if the environment is not sourced."""
    exe = shutil.which('ros2')
    if exe is None:
        pytest.fail('no `ros2` on PATH (run through scripts/in_env)', pytrace=False)
    return exe


class Processes:
    """`ros2 run` processes, each in its own session so that a signal reaches its child too."""

    def __init__(self, log_dir) -> None:
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, package: str, executable: str, *args: str,
              **kwargs) -> subprocess.Popen:
        out = open(self.log_dir / f'{name}.log', 'w')  # noqa: SIM115 (closed with the process)
        proc = start_group([ros2(), 'run', package, executable, *args], log=out,
                           env={**os.environ, 'PYTHONUNBUFFERED': '1'}, **kwargs)
        proc.log_file = out
        self.procs[name] = proc
        return proc

    def log(self, name: str) -> str:
        return (self.log_dir / f'{name}.log').read_text(errors='replace')

    def kill(self, name: str, sig: int = signal.SIGKILL) -> float:
        """Send ``sig`` to the process group of ``name``; return the monotonic time [s]."""
        t = time.monotonic()
        os.killpg(self.procs[name].pid, sig)
        return t

    def wait(self, name: str, timeout: float = 20.0) -> int:
        """Wait for ``name`` to exit (SIGKILL after ``timeout`` [s]); return its status."""
        proc = self.procs[name]
        stop_groups([proc], grace=timeout, sig=None)  # only wait; SIGKILL when late
        proc.log_file.close()
        return proc.returncode

    def stop_all(self) -> None:
        stop_groups(self.procs.values(), grace=15.0)
        for proc in self.procs.values():
            proc.log_file.close()
        clean_dead_dds_segments()  # what the SIGKILLed ones left in /dev/shm
