"""The ``ros2`` console script: the command table, parsing, exit statuses.

Only the module of the command on the command line is imported (``ros2 run`` loads no ROS
library at all). A command's ``main`` returns None or 0 for success, an int exit status, or a
string: an error line for stderr, exit status 1. Ctrl-C ends a command with status 2, an
external shutdown of rclpy with 15, a ``RuntimeError`` with its message and status 1.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Sequence

from ros2_pip.options import add_verbs, usage_hint

__all__ = ['COMMANDS', 'console_main', 'main', 'make_parser']

# command -> (module, summary). ``daemon`` is parsed when named but not offered in the list
# of commands: that list is what an unknown command prints (tests/cli pins it).
COMMANDS = {
    'bag': ('ros2_pip.bag', 'Record, inspect and play back bags'),
    'lifecycle': ('ros2_pip.lifecycle', 'States and transitions of managed (lifecycle) nodes'),
    'node': ('ros2_pip.node', 'The nodes of the graph'),
    'param': ('ros2_pip.param', 'Read and change the parameters of a node'),
    'run': ('ros2_pip.run', 'Run an executable of a package'),
    'topic': ('ros2_pip.topic', 'List, inspect, echo, time and publish topics'),
}
UNLISTED = {'daemon': ('ros2_pip.daemon', 'The graph daemon of the graph verbs')}

# ros2cli commands of a full install that this package does not have, and what to do instead.
NOT_HERE = {
    'launch': 'ros2 launch is not available here (launch and launch_ros are not on PyPI): '
              'start each node with `ros2 run <package> <executable>`',
}
NOT_HERE.update({name: f'`ros2 {name}` is a ros2cli command this stand-in does not provide'
                 for name in ('action', 'component', 'control', 'doctor', 'interface',
                              'multicast', 'pkg', 'security', 'service', 'wtf')})


class _RootParser(argparse.ArgumentParser):
    """argparse's parser, whose error for an unknown command says what to do instead."""

    def error(self, message: str) -> None:  # noqa: D102 (argparse's hook)
        for command, hint in NOT_HERE.items():
            if self.prog == 'ros2' and f"invalid choice: '{command}'" in message:
                message = f'{message}; {hint}'
                break
        super().error(message)


def _positionals(argv: Sequence[str]) -> list[str]:
    return [a for a in argv if not a.startswith('-')]


def make_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """Build the ``ros2`` parser; with ``argv``, only the command and verb it names are whole."""
    words = None if argv is None else _positionals(argv)
    command = words[0] if words else None
    verb = words[1] if words and len(words) > 1 else None
    parser = _RootParser(
        prog='ros2', description='The ROS 2 command line, for ROS 2 from PyPI.',
        epilog='ros2 daemon start|stop|status: the graph daemon (docs/ros2_cli.md).')
    parser.add_argument(
        '--use-python-default-buffering', action='store_true',
        help="keep Python's buffering of stdout (by default it is flushed at every line)")
    sub = parser.add_subparsers(title='Commands', metavar=usage_hint('ros2 <command>'))
    table = dict(COMMANDS)
    if command in UNLISTED:
        table[command] = UNLISTED[command]
    for name, (module_name, summary) in table.items():
        command_parser = sub.add_parser(name, help=summary, description=summary)
        if argv is not None and name != command:
            continue
        module = importlib.import_module(module_name)
        if hasattr(module, 'VERBS'):
            for argument in getattr(module, 'COMMAND_ARGS', ()):
                argument.add_to(command_parser)
            add_verbs(command_parser, name, module.VERBS, None if argv is None else verb)
        else:
            for argument in module.ARGS:
                argument.add_to(command_parser)
            command_parser.set_defaults(_main=module.main)
    return parser


def main(argv: Sequence[str] | None = None) -> int | str | None:
    """Run ``ros2 <argv>`` (default: ``sys.argv[1:]``); return what ``sys.exit`` takes."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = make_parser(argv)
    args = parser.parse_args(argv)
    if not args.use_python_default_buffering:
        try:
            sys.stdout.reconfigure(line_buffering=True)
        except AttributeError:  # not a text stream of its own (a test's capture)
            pass
    command = getattr(args, '_main', None)
    if command is None:
        parser.print_help()
        return 0
    try:
        return command(args)
    except KeyboardInterrupt:
        return signal.SIGINT
    except RuntimeError as error:
        return str(error)
    except Exception as error:
        # rclpy's ExternalShutdownException, recognised without importing rclpy
        executors = sys.modules.get('rclpy.executors')
        if executors is not None and isinstance(error, executors.ExternalShutdownException):
            return signal.SIGTERM
        raise


def _status(rc: int | str | None) -> int:
    if rc is None:
        return 0
    if isinstance(rc, int):
        return rc & 0xFF
    print(rc, file=sys.stderr)
    return 1


def console_main() -> None:
    """Entry point of the ``ros2`` script.

    A process that loaded rclpy ends with ``os._exit`` once its output is flushed: the
    interpreter's teardown of rclpy and Fast DDS took 0.4-0.65 s here (``bench_cli.py``
    prints the exit time), and a command has shut its own node down by then.
    """
    rc = main()
    if 'rclpy' not in sys.modules:
        sys.exit(rc)
    status = _status(rc)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader that went away: nothing more to write
            pass
    os._exit(status)
