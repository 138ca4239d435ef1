"""The start of the ``ros2`` launcher (``bin/ros2``): Python without ``site`` when it can be.

The launcher runs the interpreter with ``-S`` and the venv's site-packages on ``sys.path``,
so that no ``.pth`` file runs: the ROS wheels' hook in one re-executes the interpreter to set
the library path, which cost more CPU than a graph verb that asks the daemon
(``benchmarks/bench_cli.py``: ``python -c pass`` against ``ros2 --help``). A verb that loads
rclpy, or the message packages, is started again with a normal interpreter
(:func:`restart_with_site`), before it has read or printed anything.
"""

from __future__ import annotations

import os
import sys

__all__ = ['main', 'needs_site', 'restart_with_site']

def needs_site(argv: list[str]) -> bool:
    """Whether ``ros2 <argv>`` may load rclpy (or the message packages).

    Those that need no ROS library: ``run`` (whatever follows is the program's), ``daemon``,
    and the verbs that ask the daemon — ``param``, ``node``, ``lifecycle``, ``topic list``
    and ``topic info`` — unless they are told ``--no-daemon``. Help and usage errors neither.
    """
    words = [a for a in argv if not a.startswith('-')]
    if not words or words[0] == 'run':
        return False
    command, verb = words[0], words[1] if len(words) > 1 else None
    if command == 'bag' or (command == 'topic' and verb not in (None, 'list', 'info')):
        return True
    return verb is not None and '--no-daemon' in argv


def restart_with_site(argv: list[str] | None = None) -> None:
    """Replace this process by ``python -m ros2_pip ARGS`` with a normal start (no return).

    Nothing happens when ``site`` was imported (the interpreter started normally).
    """
    if not sys.flags.no_site:
        return
    argv = sys.argv[1:] if argv is None else argv
    sys.stdout.flush()
    os.execv(sys.executable, [sys.executable, '-m', 'ros2_pip', *argv])


def main() -> None:
    """Run ``ros2`` as the launcher asks: without ``site`` where no verb needs it."""
    argv = sys.argv[1:]
    if needs_site(argv):
        restart_with_site(argv)
    sys.argv[0] = 'ros2'
    from ros2_pip.cli import console_main

    console_main()
