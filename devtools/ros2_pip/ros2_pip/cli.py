"""Entry point of the ``ros2`` console script (``ros2 run`` and ``ros2 param`` only).

Mirrors ``ros2cli/cli.py`` of ros2cli 0.32 (Jazzy): an argparse parser named ``ros2`` with one
sub-parser per command; the selected command's ``main`` returns the exit status (``None`` or an
int), or a string that the console-script wrapper (``sys.exit(main())``) prints on stderr with
exit status 1. ``KeyboardInterrupt`` becomes ``signal.SIGINT`` (exit status 2) and a
``RuntimeError`` becomes its message, exactly as in ros2cli. Bad usage is argparse's own error
(usage line and ``ros2 <command> <verb>: error: ...`` on stderr, exit status 2).
"""

from __future__ import annotations

import argparse
import signal
from collections.abc import Sequence

from ros2_pip import param as param_command
from ros2_pip import run as run_command

__all__ = ['main', 'make_parser']


def make_parser() -> argparse.ArgumentParser:
    """Build the ``ros2`` parser with the ``run`` and ``param`` commands."""
    parser = argparse.ArgumentParser(
        prog='ros2',
        description='ros2 is an extensible command-line tool for ROS 2.',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    subparsers = parser.add_subparsers(
        title='Commands', metavar='Call `ros2 <command> -h` for more detailed usage.')
    run_parser = subparsers.add_parser(
        'run', help=run_command.DESCRIPTION, description=run_command.DESCRIPTION
    )
    run_command.add_arguments(run_parser)
    run_parser.set_defaults(_main=run_command.main)
    param_parser = subparsers.add_parser(
        'param', help=param_command.DESCRIPTION, description=param_command.DESCRIPTION
    )
    param_command.add_arguments(param_parser)
    param_parser.set_defaults(_main=lambda args: _print_help(param_parser))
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
    parser = make_parser()
    args = parser.parse_args(args=argv)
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
    return rc
