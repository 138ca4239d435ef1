"""``ros2 bag info|play|record`` with rosbag2's syntax, over the mrfob bag tools.

rosbag2 is not on PyPI. These verbs parse rosbag2 0.26 (Jazzy)'s options
(``ros2bag/verb/{info,play,record}.py``, ``ros2bag/api/__init__.py``: ``Bag path '<p>' does not
exist!`` as a usage error, ``[ERROR] [ros2bag]: ...`` messages with exit status 1) and leave
the work to mrfob_tools, imported only when a verb runs, so this package installs without
it (a clear one-line error says what is missing):

- ``info BAG [-t]``: :func:`mrfob_tools.bag.info.summarize` and ``format_summary`` (rosbag2's
  layout; ``-t`` only the topic names);
- ``play BAG [-r RATE] [-l] [--topics T ...] [--clock [HZ]] [-d DELAY]
  [--wait-for-all-acked MS]``: :func:`mrfob_tools.bag.player.play_bag` (raw CDR publishing
  with the recorded timing scaled by 1/RATE);
- ``record [-o DIR] [-s mcap|sqlite3] [-a | --all-topics | TOPIC ... | --topics T ...]
  [-d S] [-b BYTES] [--use-sim-time] [--node-name NAME]``: the project's recorder
  (:func:`mrfob_tools.record_node.main`) in this process, its node renamed to ``NAME``
  (default ``rosbag2_recorder``) with ``--ros-args -r __node:=NAME``.

Deviations from rosbag2: the recorder's own console output (``recording to ...``, one line
per topic subscribed, the counters at the end) instead of rosbag2's log lines; ``record``
knows only the options above (no services, regex, compression, QoS overrides, snapshot
mode), and ``-a`` / ``--all-topics`` record the topics whose types have a message definition
in the recorder's typestore (ROS 2 Jazzy's and mrfob_interfaces); ``play`` has
``--wait-matching-subscriptions N`` (see :mod:`mrfob_tools.bag.player`) and no keyboard
controls, services, remapping or playback limits; ``info`` has no ``-v`` (service details)
and also reads a bag whose recorder was killed (rosbag2 needs its metadata).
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


def check_positive_float(value: str) -> float:
    """Argparse type of ros2bag.api: a float > 0."""
    try:
        fvalue = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{value} is not the valid type (float)') from None
    if fvalue <= 0.0:
        raise argparse.ArgumentTypeError(f'{value} is not in the valid range (> 0.0)')
    return fvalue


def check_not_negative_float(value: str) -> float:
    """Argparse type of ros2bag.api: a float >= 0."""
    try:
        fvalue = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{value} is not the valid type (float)') from None
    if fvalue < 0.0:
        raise argparse.ArgumentTypeError(f'Value {value} is less than zero.')
    return fvalue


def check_not_negative_int(value: str) -> int:
    """Argparse type of ros2bag.api: an int >= 0."""
    try:
        ivalue = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{value} is not the valid type (int)') from None
    if ivalue < 0:
        raise argparse.ArgumentTypeError(f'Value {value} is less than zero.')
    return ivalue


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


def _play_main(args: argparse.Namespace):
    player = _mrfob_tools('bag.player')
    errors = _mrfob_tools('bag.errors')
    options = player.PlayOptions(
        rate=args.rate, topics=tuple(args.topics), loop=args.loop, clock_hz=args.clock,
        delay=args.delay, wait_acked=args.wait_for_all_acked,
        wait_matching=args.wait_matching_subscriptions)
    try:
        player.play_bag(args.bag_path, options)
    except errors.BagError as exc:
        return print_error(str(exc))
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
    """Add the ``info``, ``play`` and ``record`` verbs to ``parser``."""
    verbs = parser.add_subparsers(
        title='Commands', metavar='Call `ros2 bag <command> -h` for more detailed usage.')

    p = verbs.add_parser('info', help='Print information about a bag to the screen',
                         description='Print information about a bag to the screen')
    _add_reader_arguments(p)
    p.add_argument('-t', '--topic-name', action='store_true', help='Only display topic names.')
    p.set_defaults(_main=_info_main)

    p = verbs.add_parser('play', help='Play back ROS data from a bag',
                         description='Play back ROS data from a bag')
    _add_reader_arguments(p)
    p.add_argument(
        '--read-ahead-queue-size', type=int, default=1000,
        help='accepted for compatibility: messages are read from the bag as they are played')
    p.add_argument(
        '-r', '--rate', type=check_positive_float, default=1.0,
        help='rate at which to play back messages. Valid range > 0.0.')
    p.add_argument(
        '--topics', type=str, default=[], metavar='topic', nargs='+',
        help='Space-delimited list of topics to play.')
    p.add_argument(
        '-l', '--loop', action='store_true',
        help='enables loop playback when playing a bagfile: it starts back at the beginning '
             'on reaching the end and plays indefinitely.')
    p.add_argument(
        '--clock', type=check_positive_float, nargs='?', const=40, default=0,
        help='Publish to /clock at a specific frequency in Hz, to act as a ROS Time Source. '
             'Value must be positive. Defaults to not publishing.'
             'If specified, /clock topic in the bag file is excluded to publish.')
    p.add_argument(
        '-d', '--delay', type=check_not_negative_float, default=0.0,
        help='Sleep duration before play (each loop), in seconds. Negative durations invalid.')
    p.add_argument(
        '--disable-keyboard-controls', action='store_true',
        help='accepted for compatibility: there are no keyboard controls')
    p.add_argument(
        '--wait-for-all-acked', type=check_not_negative_int, default=-1, metavar='TIMEOUT',
        help='Wait until all published messages are acknowledged by all subscribers or until '
             'the timeout elapses in millisecond before play is terminated. '
             '0 means wait forever. Valid only for RELIABLE publishers.')
    p.add_argument(
        '--wait-matching-subscriptions', type=check_not_negative_int, default=0, metavar='N',
        help='Wait until every topic played has at least N matching subscriptions before '
             'the first message (not in rosbag2; as ros2 topic pub -w) (default: 0)')
    p.set_defaults(_main=_play_main)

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
