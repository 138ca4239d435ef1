"""The verbs' arguments, each declared once, and the verb tables the parsers are built from.

A command module lists its verbs as :class:`Verb` rows whose ``args`` name the :class:`Arg`
declarations below (or its own); :func:`add_verbs` turns them into argparse sub-parsers,
giving arguments only to the verb on the command line, so that building the parser of
``ros2 topic list`` never loads what ``ros2 topic echo`` needs.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

__all__ = [
    'GRAPH',
    'HIDDEN_NODES',
    'NODE',
    'OWN_NODE',
    'TIMEOUT',
    'Arg',
    'Exclusive',
    'Verb',
    'add_verbs',
    'arg',
    'nonnegative_int',
    'positive_float',
    'positive_int',
    'usage_hint',
]


class Arg:
    """One ``add_argument`` call: the option strings (or positional name) and its keywords."""

    __slots__ = ('flags', 'options')

    def __init__(self, flags: tuple[str, ...], options: dict) -> None:
        self.flags = flags
        self.options = options

    def add_to(self, parser) -> None:
        """Add this argument to ``parser`` (a parser or an argument group)."""
        parser.add_argument(*self.flags, **self.options)


def arg(*flags: str, **options) -> Arg:
    """Declare an argument: ``arg('--timeout', type=int, help=...)``."""
    return Arg(flags, options)


class Exclusive:
    """Arguments of which at most one may be given (an argparse mutually exclusive group)."""

    __slots__ = ('members',)

    def __init__(self, members: tuple[Arg, ...]) -> None:
        self.members = members

    def add_to(self, parser) -> None:
        """Add the group and its members to ``parser``."""
        group = parser.add_mutually_exclusive_group()
        for member in self.members:
            member.add_to(group)


class Verb:
    """A verb of a command: its name, one-line summary, entry point and arguments.

    ``args`` is a sequence of :class:`Arg` and :class:`Exclusive`, or a function returning
    one (for a verb whose choices come from rclpy, so that other verbs never load it).
    """

    __slots__ = ('name', 'summary', 'main', 'args')

    def __init__(self, name: str, summary: str, main: Callable[[argparse.Namespace], object],
                 args: Sequence | Callable[[], Sequence] = ()) -> None:
        self.name = name
        self.summary = summary
        self.main = main
        self.args = args


def usage_hint(command: str) -> str:
    """Return the sub-command metavar argparse shows (and repeats in ``invalid choice``)."""
    return f'Call `{command} -h` for more detailed usage.'


def add_verbs(parser: argparse.ArgumentParser, command: str, verbs: Sequence[Verb],
              selected: str | None) -> None:
    """Add ``verbs`` to ``parser`` as sub-commands; only ``selected`` gets its arguments.

    ``selected`` None builds every verb completely (for tests and documentation). A command
    given without a verb prints its help.
    """
    sub = parser.add_subparsers(title='Commands', metavar=usage_hint(f'ros2 {command} <command>'))
    for verb in verbs:
        verb_parser = sub.add_parser(verb.name, help=verb.summary, description=verb.summary)
        if selected is None or verb.name == selected:
            for argument in verb.args() if callable(verb.args) else verb.args:
                argument.add_to(verb_parser)
        verb_parser.set_defaults(_main=verb.main)
    parser.set_defaults(_main=lambda _args: parser.print_help())


# --------------------------------------------------------------------------- value types


def positive_float(text: str) -> float:
    """Parse a number > 0 (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f'{text} is not > 0')
    return value


def positive_int(text: str) -> int:
    """Parse a whole number > 0 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a whole number') from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f'{text} is not > 0')
    return value


def nonnegative_int(text: str) -> int:
    """Parse a whole number >= 0 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a whole number') from None
    if value < 0:
        raise argparse.ArgumentTypeError(f'{text} is negative')
    return value


# --------------------------------------------------------------------------- shared arguments

# A verb that reads the graph, through the daemon unless --no-daemon.
SPIN_TIME = arg(
    '--spin-time', type=positive_float, default=None, metavar='S',
    help='discovery time: a list waits until the graph has been discovered this long (a '
         'running daemon has); a verb about one node or topic waits up to this long for it '
         '(default: 3.5)')
USE_SIM_TIME = arg('-s', '--use-sim-time', action='store_true',
                   help="run this command's own node on simulation time (/clock)")
NO_DAEMON = arg('--no-daemon', action='store_true',
                help='discover the graph in this process instead of asking the daemon')
GRAPH = (SPIN_TIME, USE_SIM_TIME, NO_DAEMON)
OWN_NODE = (SPIN_TIME, USE_SIM_TIME)  # verbs that subscribe or publish from their own node

NODE = arg('node_name', help='node name, e.g. /controller (the leading / may be left out)')
HIDDEN_NODES = arg('--include-hidden-nodes', action='store_true',
                   help='also consider hidden nodes (a name starting with _)')
TIMEOUT = arg('--timeout', metavar='N', type=int, default=1,
              help='wait up to N seconds for the node to appear, or --spin-time if that is '
                   'longer (default: %(default)s)')
