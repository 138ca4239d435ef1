"""``ros2 run <package> <executable> [argv ...]`` resolved through the ament index.

Copied from ros2cli 0.32 (Jazzy): ``ros2run/command/run.py`` (arguments ``--prefix``,
``package_name``, ``executable_name``, ``argv`` as ``argparse.REMAINDER``; the messages
``Package '<pkg>' not found``, ``No executable found`` and ``Multiple executables found:``),
``ros2pkg/api/__init__.py`` (``get_prefix_path`` = ``ament_index_python.get_package_prefix``,
``get_executable_paths``: every file under ``<prefix>/lib/<package>`` that is executable,
hidden directories skipped) and ``ros2run/api/__init__.py`` (``get_executable_path``,
``run_executable``: SIGINT and SIGTERM received by ``ros2 run`` are forwarded to the child,
ros2cli PR #899; the child's exit status is returned, a child killed by signal N gives -N,
which ``sys.exit`` turns into status 256 - N, as with ros2cli; a non-zero status is reported
as ``[ros2run]: <signal description>`` or ``[ros2run]: Process exited with failure <rc>``).
The environment is passed to the child untouched. Windows-only branches are left out.
"""

from __future__ import annotations

import argparse
import os
import shlex
import signal
import subprocess

__all__ = [
    'DESCRIPTION',
    'MultipleExecutables',
    'PackageNotFound',
    'add_arguments',
    'get_executable_path',
    'get_executable_paths',
    'main',
    'run_executable',
]

DESCRIPTION = 'Run a package specific executable'
ROS2RUN_MSG_PREFIX = '[ros2run]:'


class PackageNotFound(Exception):  # noqa: N818 (ros2cli name)
    """No package of that name in the ament index (AMENT_PREFIX_PATH)."""

    def __init__(self, package_name: str) -> None:
        super().__init__(package_name)
        self.package_name = package_name


class MultipleExecutables(Exception):  # noqa: N818 (ros2cli name)
    """More than one executable file of that name under ``<prefix>/lib/<package>``."""

    def __init__(self, paths) -> None:
        super().__init__(list(paths))
        self.paths = list(paths)


def get_prefix_path(package_name: str) -> str | None:
    """Install prefix of ``package_name`` from the ament index, ``None`` if unknown."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        return get_package_prefix(package_name)
    except (PackageNotFoundError, ValueError):
        return None


def get_executable_paths(*, package_name: str) -> list[str]:
    """All executable files below ``<prefix>/lib/<package_name>``, sorted, hidden dirs skipped."""
    prefix_path = get_prefix_path(package_name)
    if prefix_path is None:
        raise PackageNotFound(package_name)
    base_path = os.path.join(prefix_path, 'lib', package_name)
    executable_paths = []
    for dirpath, dirnames, filenames in os.walk(base_path):
        # ignore folder starting with .
        dirnames[:] = [d for d in dirnames if d[0] not in ['.']]
        dirnames.sort()
        # select executable files
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if os.access(path, os.X_OK):
                executable_paths.append(path)
    return executable_paths


def get_executable_path(*, package_name: str, executable_name: str) -> str | None:
    """Path of ``executable_name`` of ``package_name``, ``None`` if there is none."""
    paths = [
        p for p in get_executable_paths(package_name=package_name)
        if os.path.basename(p) == executable_name
    ]
    if not paths:
        return None
    if len(paths) > 1:
        raise MultipleExecutables(paths)
    return paths[0]


def run_executable(*, path: str, argv: list[str], prefix: list[str] | None = None) -> int:
    """Run ``[*prefix, path, *argv]``, forward SIGINT/SIGTERM to it, return its exit status."""
    cmd = [path] + argv
    if prefix is not None:
        cmd = prefix + cmd

    # Unlike ros2cli, the handlers are installed *before* the child starts: a signal that
    # arrives between the child's start and the handler installation would otherwise kill
    # this process alone and orphan the child. A signal seen before the child exists is
    # forwarded as soon as it does.
    children: list[subprocess.Popen] = []
    pending: list[int] = []

    def signal_handler(sig, frame):
        print(ROS2RUN_MSG_PREFIX, 'Received signal: ', signal.strsignal(sig), flush=True)
        if not children:
            pending.append(sig)
        elif children[0].poll() is None:
            # If child process is running, forward the signal to it
            children[0].send_signal(sig)

    signal.signal(signal.SIGINT, signal_handler)
    signal.signal(signal.SIGTERM, signal_handler)

    process = subprocess.Popen(cmd)
    children.append(process)
    for sig in pending:
        process.send_signal(sig)

    while process.returncode is None:
        try:
            process.communicate()
        except KeyboardInterrupt:
            # the subprocess will also receive the signal and should shut down
            # therefore we continue here until the process has finished
            pass
    if process.returncode != 0:
        if -process.returncode in signal.valid_signals():
            # a negative value -N indicates that the child was terminated by signal N.
            print(ROS2RUN_MSG_PREFIX, signal.strsignal(-process.returncode), flush=True)
        else:
            # print general failure message instead.
            print(ROS2RUN_MSG_PREFIX, f'Process exited with failure {process.returncode}',
                  flush=True)
    return process.returncode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``ros2 run`` (same names, order and help as ros2cli)."""
    parser.add_argument(
        '--prefix',
        help='Prefix command, which should go before the executable. '
             'Command must be wrapped in quotes if it contains spaces '
             "(e.g. --prefix 'gdb -ex run --args').")
    parser.add_argument('package_name', help='Name of the ROS package')
    parser.add_argument('executable_name', help='Name of the executable')
    parser.add_argument(
        'argv', nargs=argparse.REMAINDER,
        help='Pass arbitrary arguments to the executable')


def main(args: argparse.Namespace) -> int | str:
    """Resolve and run the executable; return its exit status or an error message."""
    try:
        path = get_executable_path(
            package_name=args.package_name, executable_name=args.executable_name)
    except PackageNotFound:
        raise RuntimeError(f"Package '{args.package_name}' not found") from None
    except MultipleExecutables as e:
        msg = 'Multiple executables found:'
        for p in e.paths:
            msg += f'\n- {p}'
        raise RuntimeError(msg) from None
    if path is None:
        return 'No executable found'
    prefix = shlex.split(args.prefix) if args.prefix is not None else None
    return run_executable(path=path, argv=args.argv, prefix=prefix)
