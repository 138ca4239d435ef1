"""``ros2 bag info|record`` with rosbag2's syntax, over the mrfob bag tools.

rosbag2 is not on PyPI. These verbs parse rosbag2 0.26 (Jazzy)'s options
(``ros2bag/verb/{info,record}.py``, ``ros2bag/api/__init__.py``: ``Bag path '<p>' does not
exist!`` as a usage error, ``[ERROR] [ros2bag]: ...`` messages with exit status 1) and leave
the work to mrfob_tools, imported only when a verb runs, so this package installs without
it (a clear one-line error says what is missing):

- ``info BAG [-t]``: :func:`mrfob_tools.bag.info.summarize` and ``format_summary`` (rosbag2's
  layout; ``-t`` only the topic names);
- ``record [-o DIR] [-s mcap|sqlite3] [-a | --all-topics | TOPIC ... | --topics T ...]
  [-d S] [-b BYTES] [--use-sim-time] [--node-name NAME]``: the project's recorder
  (:func:`mrfob_tools.record_node.main`) in this process, its node renamed to ``NAME``
  (default ``rosbag2_recorder``) with ``--ros-args -r __node:=NAME``.

Deviations from rosbag2: the recorder's own console output (``recording to ...``, one line
per topic subscribed, the counters at the end) instead of rosbag2's log lines; ``record``
knows only the options above (no services, regex, compression, QoS overrides, snapshot
mode), and ``-a`` / ``--all-topics`` record the topics whose types have a message definition
in the recorder's typestore (ROS 2 Jazzy's and mrfob_interfaces); ``info`` has no ``-v``
(service details) and also reads a bag whose recorder was killed (rosbag2 needs its
metadata).
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import os

__all__ = ['DESCRIPTION', 'add_arguments']

DESCRIPTION = 'Various rosbag related sub-commands'
STORAGES = ('mcap', 'sqlite3')


def print_error(string: str) -> str:
    """Return rosbag2's error line (ros2bag.api.print_error)."""
    return f'[ERROR] [ros2bag]: {string}'


def print_warn(string: str) -> str:
    """Return rosbag2's warning line (ros2bag.api.print_warn)."""
    return f'[WARN] [ros2bag]: {string}'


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


def _record_main(args: argparse.Namespace):
    if args.topics_positional:
        args.topics = args.topics_positional
    if not (args.all or args.all_topics or args.topics):
        return print_error('Need to specify at least one option out of --all, --all-topics '
                           'or --topics')
    if (args.all or args.all_topics) and args.topics:
        print(print_warn('--all or --all-topics will override --topics'))
    uri = args.output or datetime.datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    if os.path.isdir(uri):
        return print_error(f"Output folder '{uri}' already exists.")
    record_node = _mrfob_tools('record_node')
    argv = ['ros2 bag record', '-o', uri, '-s', args.storage]
    if args.all or args.all_topics:
        argv.append('--all')
    else:
        argv += args.topics
    if args.max_bag_duration > 0:
        argv += ['--max-bag-duration', str(args.max_bag_duration)]
    if args.max_bag_size > 0:
        argv += ['--max-bag-size', str(args.max_bag_size)]
    argv += ['--ros-args', '-r', f'__node:={args.node_name}']
    if args.use_sim_time:
        argv += ['-p', 'use_sim_time:=true']
    return record_node.main(argv) or None


# --------------------------------------------------------------------------- parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``info`` and ``record`` verbs to ``parser``."""
    verbs = parser.add_subparsers(
        title='Commands', metavar='Call `ros2 bag <command> -h` for more detailed usage.')

    p = verbs.add_parser('info', help='Print information about a bag to the screen',
                         description='Print information about a bag to the screen')
    _add_reader_arguments(p)
    p.add_argument('-t', '--topic-name', action='store_true', help='Only display topic names.')
    p.set_defaults(_main=_info_main)

    p = verbs.add_parser('record', help='Record ROS data to a bag',
                         description='Record ROS data to a bag')
    _add_record_arguments(p)
    p.set_defaults(_main=_record_main)


def _add_reader_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('bag_path', type=check_path_exists, help='Bag to open')
    p.add_argument(
        '-s', '--storage', default='', choices=STORAGES,
        help='Storage implementation of bag. '
             'By default attempts to detect automatically - use this argument to override.')


def _add_record_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        '-o', '--output',
        help='Destination of the bagfile to create, '
             'defaults to a timestamped folder in the current directory.')
    p.add_argument(
        '-s', '--storage', default='mcap', choices=STORAGES,
        help="Storage identifier to be used, defaults to '%(default)s'.")
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        'topics_positional', type=str, default=[], metavar='[Topic ...]', nargs='*',
        help='Space-delimited list of topics to record. (deprecated)')
    group.add_argument(
        '--topics', type=str, default=[], metavar='Topic', nargs='+',
        help='Space-delimited list of topics to record.')
    p.add_argument(
        '-a', '--all', action='store_true',
        help='Record all topics (Exclude hidden topic).')
    p.add_argument(
        '--all-topics', action='store_true',
        help='Record all topics (Exclude hidden topic).')
    p.add_argument(
        '-b', '--max-bag-size', type=int, default=0,
        help='Maximum size in bytes before the bagfile will be split. '
             'Default: %(default)d, recording written in single bagfile and splitting '
             'is disabled.')
    p.add_argument(
        '-d', '--max-bag-duration', type=int, default=0,
        help='Maximum duration in seconds before the bagfile will be split. '
             'Default: %(default)d, recording written in single bagfile and splitting '
             'is disabled. If both splitting by size and duration are enabled, '
             'the bag will split at whichever threshold is reached first.')
    p.add_argument(
        '--use-sim-time', action='store_true', default=False,
        help='Use simulation time for message timestamps by subscribing to the /clock topic.')
    p.add_argument(
        '--node-name', type=str, default='rosbag2_recorder',
        help='Specify the recorder node name. Default is %(default)s.')
