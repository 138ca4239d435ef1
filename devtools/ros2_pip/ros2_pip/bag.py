"""``ros2 bag info|play|record`` with rosbag2's options, done by the project's bag tools.

rosbag2 is not on PyPI. The verbs take rosbag2's option names and messages and hand the work
to ``mrfob_tools`` (``bag.info``, ``bag.player``, ``record_node``), imported only when a
verb runs, so that this package installs without the workspace; without it a verb says so
in one line. What differs from rosbag2 is listed in docs/ros2_cli.md.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import os

from ros2_pip.options import Exclusive, Verb, arg

__all__ = ['VERBS']

STORAGES = ('mcap', 'sqlite3')


def _error(text: str) -> str:
    """rosbag2's error line."""
    return f'[ERROR] [ros2bag]: {text}'


def _tools(module: str):
    try:
        return importlib.import_module(f'mrfob_tools.{module}')
    except ImportError as error:
        raise RuntimeError(
            f'ros2 bag needs the mrfob_tools package of the mrfob workspace (run `make setup` '
            f'and source scripts/env.sh): {error}') from None


# --------------------------------------------------------------------------- value types


def existing_path(text: str) -> str:
    """Check that a path exists (argparse type; rosbag2's message)."""
    if not os.path.exists(text):
        raise argparse.ArgumentTypeError(f"Bag path '{text}' does not exist!")
    return text


def _number(kind, text: str):
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'{text} is not the valid type ({kind.__name__})') from None


def positive_rate(text: str) -> float:
    """Parse a float > 0 (argparse type; rosbag2's message)."""
    value = _number(float, text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f'{text} is not in the valid range (> 0.0)')
    return value


def not_negative(kind):
    """Make an argparse type: a ``kind`` (int or float) >= 0, with rosbag2's message."""
    def check(text: str):
        value = _number(kind, text)
        if value < 0:
            raise argparse.ArgumentTypeError(f'Value {text} is less than zero.')
        return value

    check.__name__ = f'not_negative_{kind.__name__}'
    return check


# --------------------------------------------------------------------------- verbs


def _info(args: argparse.Namespace) -> str | None:
    info = _tools('bag.info')
    errors = _tools('bag.errors')
    try:
        summary = info.summarize(args.bag_path)
    except errors.BagError as error:
        return _error(str(error))
    if not args.topic_name:
        print(info.format_summary(summary))
        return None
    for topic in summary.topics:
        if not info.is_service_event_topic(topic.name, topic.msgtype):
            print(topic.name)
    return None


def _play(args: argparse.Namespace) -> str | None:
    player = _tools('bag.player')
    errors = _tools('bag.errors')
    options = player.PlayOptions(
        rate=args.rate, topics=tuple(args.topics), loop=args.loop, clock_hz=args.clock,
        delay=args.delay, wait_acked=args.wait_for_all_acked,
        wait_matching=args.wait_matching_subscriptions)
    try:
        player.play_bag(args.bag_path, options)
    except errors.BagError as error:
        return _error(str(error))
    return None


def _record(args: argparse.Namespace) -> int | str | None:
    topics = args.topics_positional or args.topics
    every = args.all or args.all_topics
    if not (every or topics):
        return _error('Need to specify at least one option out of --all, --all-topics or '
                      '--topics')
    if every and topics:
        print('[WARN] [ros2bag]: --all or --all-topics will override --topics')
    out = args.output or datetime.datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    if os.path.isdir(out):
        return _error(f"Output folder '{out}' already exists.")
    recorder = _tools('record_node')
    argv = ['ros2 bag record', '-o', out, '-s', args.storage,
            *(['--all'] if every else topics)]
    if args.max_bag_duration > 0:
        argv += ['--max-bag-duration', str(args.max_bag_duration)]
    if args.max_bag_size > 0:
        argv += ['--max-bag-size', str(args.max_bag_size)]
    argv += ['--ros-args', '-r', f'__node:={args.node_name}']
    if args.use_sim_time:
        argv += ['-p', 'use_sim_time:=true']
    return recorder.main(argv) or None


BAG = arg('bag_path', type=existing_path, help='the bag directory')
STORAGE = arg('-s', '--storage', default='', choices=STORAGES,
              help='the storage format (default: found from the files)')
SPLIT_HELP = ('start a new file after this many {} (default: %(default)s, one file; with '
              'both limits, whichever comes first)')

VERBS = (
    Verb('info', "Print a bag's files, duration and per-topic message counts", _info, (
        BAG, STORAGE,
        arg('-t', '--topic-name', action='store_true', help='print only the topic names'),
    )),
    Verb('play', "Publish a bag's messages with their recorded timing", _play, (
        BAG, STORAGE,
        arg('--read-ahead-queue-size', type=int, default=1000, metavar='N',
            help='accepted; messages are read as they are played'),
        arg('-r', '--rate', type=positive_rate, default=1.0,
            help='playback speed factor (> 0; default: %(default)s)'),
        arg('--topics', default=[], metavar='topic', nargs='+', help='play only these topics'),
        arg('-l', '--loop', action='store_true', help='start again at the end, until Ctrl-C'),
        arg('--clock', type=positive_rate, nargs='?', const=40, default=0, metavar='HZ',
            help="publish the bag's time on /clock at HZ (default HZ: 40; the bag's own "
                 '/clock is then not played)'),
        arg('-d', '--delay', type=not_negative(float), default=0.0, metavar='S',
            help='wait S seconds before playing (and before each loop)'),
        arg('--disable-keyboard-controls', action='store_true',
            help='accepted; there are no keyboard controls'),
        arg('--wait-for-all-acked', type=not_negative(int), default=-1, metavar='TIMEOUT',
            help='at the end, wait up to TIMEOUT ms (0: forever) for every reliable '
                 'subscriber to acknowledge every message'),
        arg('--wait-matching-subscriptions', type=not_negative(int), default=0, metavar='N',
            help='before the first message, wait for N matching subscriptions on every '
                 'topic played (not in rosbag2; as topic pub -w; default: %(default)s)'),
    )),
    Verb('record', 'Record topics into a new bag', _record, (
        arg('-o', '--output', help='the bag directory to make (default: '
                                   'rosbag2_<date>-<time> here)'),
        arg('-s', '--storage', default='mcap', choices=STORAGES,
            help='the storage format (default: %(default)s)'),
        Exclusive((
            arg('topics_positional', default=[], metavar='[Topic ...]', nargs='*',
                help='the topics (the older way of giving them)'),
            arg('--topics', default=[], metavar='Topic', nargs='+', help='the topics'),
        )),
        arg('-a', '--all', action='store_true', help='every topic but hidden ones'),
        arg('--all-topics', action='store_true', help='the same as --all'),
        arg('-b', '--max-bag-size', type=int, default=0, metavar='BYTES',
            help=SPLIT_HELP.format('bytes')),
        arg('-d', '--max-bag-duration', type=int, default=0, metavar='S',
            help=SPLIT_HELP.format('seconds')),
        arg('--use-sim-time', action='store_true',
            help='stamp the messages with simulation time (/clock)'),
        arg('--node-name', default='rosbag2_recorder',
            help="the recorder node's name (default: %(default)s)"),
    )),
)
