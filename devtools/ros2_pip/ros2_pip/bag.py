"""``ros2 bag info`` with rosbag2's syntax, over the mrfob bag tools.

rosbag2 is not on PyPI. These verbs parse rosbag2 0.26 (Jazzy)'s options
(``ros2bag/verb/info.py``, ``ros2bag/api/__init__.py``: ``Bag path '<p>' does not
exist!`` as a usage error, ``[ERROR] [ros2bag]: ...`` messages with exit status 1) and leave
the work to mrfob_tools, imported only when a verb runs, so this package installs without
it (a clear one-line error says what is missing):

- ``info BAG [-t]``: :func:`mrfob_tools.bag.info.summarize` and ``format_summary`` (rosbag2's
  layout; ``-t`` only the topic names).

Deviations from rosbag2: ``info`` has no ``-v`` (service details) and also reads a bag
whose recorder was killed (rosbag2 needs its metadata).
"""

from __future__ import annotations

import argparse
import importlib
import os

__all__ = ['DESCRIPTION', 'add_arguments']

DESCRIPTION = 'Various rosbag related sub-commands'
STORAGES = ('mcap', 'sqlite3')


def print_error(string: str) -> str:
    """Return rosbag2's error line (ros2bag.api.print_error)."""
    return f'[ERROR] [ros2bag]: {string}'


def _mrfob_tools(module: str):
    """Import ``mrfob_tools.<module>`` or fail with one line saying what is missing."""
    try:
        return importlib.import_module(f'mrfob_tools.{module}')
    except ImportError as exc:
        raise RuntimeError(
            f'ros2 bag needs the mrfob_tools package of the mrfob workspace (run `make setup` '
            f'and source scripts/env.sh): {exc}') from None


def check_path_exists(value: str) -> str:
    """Argparse type of ros2bag.api: an existing path."""
    if os.path.exists(value):
        return value
    raise argparse.ArgumentTypeError(f"Bag path '{value}' does not exist!")


# --------------------------------------------------------------------------- verbs


def _info_main(args: argparse.Namespace):
    info = _mrfob_tools('bag.info')
    errors = _mrfob_tools('bag.errors')
    try:
        summary = info.summarize(args.bag_path)
    except errors.BagError as exc:
        return print_error(str(exc))
    if args.topic_name:
        for topic in summary.topics:
            if not info.is_service_event_topic(topic.name, topic.msgtype):
                print(topic.name)
    else:
        print(info.format_summary(summary))
    return None


# --------------------------------------------------------------------------- parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``info`` verb to ``parser``."""
    verbs = parser.add_subparsers(
        title='Commands', metavar='Call `ros2 bag <command> -h` for more detailed usage.')

    p = verbs.add_parser('info', help='Print information about a bag to the screen',
                         description='Print information about a bag to the screen')
    _add_reader_arguments(p)
    p.add_argument('-t', '--topic-name', action='store_true', help='Only display topic names.')
    p.set_defaults(_main=_info_main)


def _add_reader_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('bag_path', type=check_path_exists, help='Bag to open')
    p.add_argument(
        '-s', '--storage', default='', choices=STORAGES,
        help='Storage implementation of bag. '
             'By default attempts to detect automatically - use this argument to override.')
