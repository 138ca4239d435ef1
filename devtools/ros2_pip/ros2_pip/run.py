"""``ros2 run [--prefix CMD] PACKAGE EXECUTABLE [ARGS ...]``: start a package's program.

The program is the one executable file called EXECUTABLE below ``<prefix>/lib/PACKAGE``,
``<prefix>`` being the package's entry in the ament index. It gets ARGS and the environment
unchanged; SIGINT and SIGTERM sent to ``ros2 run`` are passed on to it and ``ros2 run`` ends
with its exit status. No ROS library is loaded: bringup and the tests start every node this
way, and what it costs is a Python start-up.
"""

from __future__ import annotations

import argparse
import os
import shlex
import signal
import subprocess

from ros2_pip.options import arg

__all__ = ['ARGS', 'find_executable', 'main', 'run_forwarding_signals']

TAG = '[ros2run]:'  # ros2cli's prefix of the lines ros2 run prints itself
FORWARDED = (signal.SIGINT, signal.SIGTERM)

ARGS = (
    arg('--prefix', metavar='CMD',
        help="a command to put before the executable, split as a shell would, e.g. "
             "--prefix 'gdb -ex run --args'"),
    arg('package_name', help='the ROS package'),
    arg('executable_name', help='the executable of that package'),
    arg('argv', nargs=argparse.REMAINDER,
        help='everything after the executable is passed to it unchanged'),
)


def _package_prefix(package: str) -> str:
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        return get_package_prefix(package)
    except (PackageNotFoundError, ValueError):  # unknown, or not a valid package name
        raise RuntimeError(f"Package '{package}' not found") from None


def find_executable(package: str, executable: str) -> str | None:
    """Path of ``executable`` of ``package``, None when there is no such executable file.

    Raises
    ------
    RuntimeError
        No such package, or more than one file of that name (the message lists them).
    """
    found = []
    for folder, folders, files in os.walk(os.path.join(_package_prefix(package), 'lib', package)):
        folders[:] = sorted(f for f in folders if not f.startswith('.'))
        path = os.path.join(folder, executable)
        if executable in files and os.access(path, os.X_OK):
            found.append(path)
    if len(found) > 1:
        raise RuntimeError('\n- '.join(['Multiple executables found:', *found]))
    return found[0] if found else None


def run_forwarding_signals(command: list[str]) -> int:
    """Run ``command``, pass SIGINT/SIGTERM on to it, return its status (-N: killed by N).

    The handlers are in place before the child starts: a signal that arrives while it is
    being started is passed on once it runs, instead of ending this process alone and
    leaving the child behind.
    """
    child: subprocess.Popen | None = None
    early: list[int] = []

    def pass_on(signum: int, _frame) -> None:
        print(f'{TAG} Received signal:  {signal.strsignal(signum)}', flush=True)
        if child is None:
            early.append(signum)
        elif child.returncode is None:
            child.send_signal(signum)

    for signum in FORWARDED:
        signal.signal(signum, pass_on)
    child = subprocess.Popen(command)
    for signum in early:
        child.send_signal(signum)
    status = child.wait()  # retried by Python when a signal interrupts it
    if status < 0 and -status in signal.valid_signals():
        print(f'{TAG} {signal.strsignal(-status)}', flush=True)
    elif status != 0:
        print(f'{TAG} Process exited with failure {status}', flush=True)
    return status


def main(args: argparse.Namespace) -> int | str:
    """Find the executable and run it; its exit status, or the error line."""
    path = find_executable(args.package_name, args.executable_name)
    if path is None:
        return 'No executable found'
    prefix = shlex.split(args.prefix) if args.prefix is not None else []
    return run_forwarding_signals([*prefix, path, *args.argv])
