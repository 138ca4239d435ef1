"""Entry point of the ``ros2`` console script: bag, lifecycle, node, param, run, topic.

Mirrors ``ros2cli/cli.py`` of ros2cli 0.32 (Jazzy): an argparse parser named ``ros2`` with one
sub-parser per command (sorted by name) and ``--use-python-default-buffering`` (otherwise
stdout is line buffered, so ``topic echo`` output reaches a pipe at once); the selected
command's ``main`` returns the exit status (``None`` or an int), or a string that the
console-script wrapper (``sys.exit(main())``) prints on stderr with exit status 1.
``KeyboardInterrupt`` becomes ``signal.SIGINT`` (exit status 2), rclpy's
``ExternalShutdownException`` ``signal.SIGTERM`` (15) and a ``RuntimeError`` its message,
exactly as in ros2cli. Bad usage is argparse's own error (usage line and ``ros2 <command>
<verb>: error: ...`` on stderr, exit status 2). :func:`console_main` skips the interpreter's
slow teardown of rclpy once a command has shut its contexts down.

Deviation: an unknown command keeps argparse's ``invalid choice: ... (choose from ...)`` line,
which lists the commands there are, and ends it with what to do instead when the command is
one of ros2cli's (``launch``: start the nodes with ``ros2 run``).
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
from collections.abc import Sequence

from ros2_pip import bag as bag_command
from ros2_pip import lifecycle as lifecycle_command
from ros2_pip import node_command
from ros2_pip import param as param_command
from ros2_pip import run as run_command
from ros2_pip import topic as topic_command

__all__ = ['console_main', 'main', 'make_parser']

# ros2cli commands of a full ROS 2 install that this stand-in does not provide.
_ROS2CLI_COMMANDS = ('action', 'component', 'control', 'daemon', 'doctor', 'interface',
                     'launch', 'multicast', 'pkg', 'security', 'service', 'wtf')
_HINTS = {
    'launch': 'ros2 launch is not available here (launch and launch_ros are not on PyPI): '
              'start each node with `ros2 run <package> <executable>`',
}


class _RootParser(argparse.ArgumentParser):
    """The ``ros2`` parser: argparse's error line, with a hint for an unknown command."""

    def error(self, message: str) -> None:  # noqa: D102 (argparse API)
        match = re.search(r"invalid choice: '([^']*)'", message)
        if match and message.startswith('argument Call `ros2 <command> -h`'):
            command = match.group(1)
            if command in _HINTS:
                message += f'; {_HINTS[command]}'
            elif command in _ROS2CLI_COMMANDS:
                message += f'; `ros2 {command}` is a ros2cli command this stand-in does not ' \
                           'provide'
        super().error(message)


_COMMANDS = (
    ('bag', bag_command),
    ('lifecycle', lifecycle_command),
    ('node', node_command),
    ('param', param_command),
    ('run', run_command),
    ('topic', topic_command),
)


def _selected_command(argv: Sequence[str]) -> str | None:
    """Return the command word of ``argv`` (its first argument that is not an option)."""
    for arg in argv:
        if not arg.startswith('-'):
            return arg
    return None


def make_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """Build the ``ros2`` parser; only the command named in ``argv`` gets its arguments.

    As ros2cli's ``add_subparsers_on_demand``: the other commands are listed (for the help and
    argparse's choices) without their verbs, so ``ros2 run`` never loads rclpy. With no
    command in ``argv`` (``None``: every command) all are complete.
    """
    selected = None if argv is None else _selected_command(argv)
    parser = _RootParser(
        prog='ros2',
        description='ros2 is an extensible command-line tool for ROS 2.',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        '--use-python-default-buffering', action='store_true', default=False,
        help='Do not force line buffering in stdout and instead use the python default '
             'buffering, which might be affected by PYTHONUNBUFFERED/-u and depends on '
             'whatever stdout is interactive or not')
    subparsers = parser.add_subparsers(
        title='Commands', metavar='Call `ros2 <command> -h` for more detailed usage.')
    for name, module in _COMMANDS:
        command_parser = subparsers.add_parser(
            name, help=module.DESCRIPTION, description=module.DESCRIPTION)
        if selected is not None and name != selected:
            continue
        module.add_arguments(command_parser)
        if name == 'run':
            command_parser.set_defaults(_main=module.main)
        else:
            command_parser.set_defaults(
                _main=lambda args, p=command_parser: _print_help(p))
    return parser


def _print_help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 0


def main(argv: Sequence[str] | None = None) -> int | str | None:
    """Parse ``argv`` (default ``sys.argv[1:]``) and run the selected command.

    Returns
    -------
    int, str or None
        Exit status for ``sys.exit``: ``None``/0 on success, a string is an error message
        (printed on stderr by ``sys.exit``, status 1), ``ros2 run`` returns the child's status.
    """
    if argv is None:
        argv = sys.argv[1:]
    parser = make_parser(argv)
    args = parser.parse_args(args=argv)
    if not args.use_python_default_buffering:
        try:
            sys.stdout.reconfigure(line_buffering=True)
        except AttributeError:  # not a TextIOWrapper (as ros2cli, which then patches print)
            pass
    command_main = getattr(args, '_main', None)
    if command_main is None:
        parser.print_help()
        return 0
    try:
        rc = command_main(args)
    except KeyboardInterrupt:
        rc = signal.SIGINT
    except RuntimeError as e:
        rc = str(e)
    except Exception as e:
        # rclpy's ExternalShutdownException, without importing rclpy for `ros2 run`
        executors = sys.modules.get('rclpy.executors')
        if executors is None or not isinstance(e, executors.ExternalShutdownException):
            raise
        rc = signal.SIGTERM
    return rc


def console_main() -> None:
    """Entry point of the ``ros2`` script: ``sys.exit(main())``, without rclpy's teardown.

    A command that used rclpy has destroyed its nodes and shut its contexts down when it
    returns; the interpreter's teardown of rclpy and Fast DDS still took 0.4-0.65 s here
    (0.01-0.05 s without it), so such a process flushes its output and ends with
    ``os._exit`` and the status ``sys.exit`` would give: 0 for None, the int, or 1 after
    printing a message on stderr. ``ros2 run`` (no rclpy) exits normally.
    """
    rc = main()
    if 'rclpy' not in sys.modules:
        sys.exit(rc)
    if rc is None:
        status = 0
    elif isinstance(rc, int):
        status = int(rc) & 0xFF
    else:
        print(rc, file=sys.stderr)
        status = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be written anyway
            pass
    os._exit(status)
