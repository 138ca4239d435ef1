"""``ros2 topic list|info|echo|hz|pub``: topics of the graph, their messages and their rate.

``list`` and ``info`` ask the graph (``ros2_pip.graph``); ``echo``, ``hz`` and ``pub``
subscribe or publish from a node of their own (``ros2_pip.echo``, ``hz``, ``pub``).
"""

from __future__ import annotations

import argparse

from ros2_pip import echo, hz, pub
from ros2_pip.graph import DISCOVERY, open_graph
from ros2_pip.names import absolute, is_hidden_name
from ros2_pip.options import GRAPH, Verb, arg

__all__ = ['COMMAND_ARGS', 'VERBS']

HIDDEN_TOPICS_HELP = 'also consider hidden topics (a part of the name starting with _)'
COMMAND_ARGS = (arg('--include-hidden-topics', action='store_true', help=HIDDEN_TOPICS_HELP),)


def _block(rows: list, published: bool) -> str:
    """``-v``'s block of the topics that have publishers, or subscribers."""
    title, noun, column = (('Published topics:', 'publisher', 2) if published
                           else ('Subscribed topics:', 'subscriber', 3))
    lines = [title]
    for row in rows:
        name, types, count = row[0], row[1], row[column]
        if count:
            lines.append(f' * {name} [{", ".join(types)}] {count} {noun}{"s" * (count > 1)}')
    return '\n'.join(lines) + '\n'


def _list(args: argparse.Namespace) -> None:
    with open_graph(args) as graph:
        graph.discovered(args.spin_time)
        rows = graph.call('topics', counts=args.verbose)
    rows = sorted(r for r in rows if args.include_hidden_topics or not is_hidden_name(r[0]))
    if args.count_topics:
        print(len(rows))
    elif args.verbose:
        print(_block(rows, published=True))
        print(_block(rows, published=False))
    else:
        for name, types, *_ in rows:
            print(f'{name} [{", ".join(types)}]' if args.show_types else name)


def _info(args: argparse.Namespace) -> str | None:
    topic = absolute(args.topic_name)
    with open_graph(args) as graph:
        spin_time = args.spin_time
        types = graph.call('find_topic', topic=topic,
                           timeout=DISCOVERY if spin_time is None else spin_time)
        if types is None:
            return f"Unknown topic '{args.topic_name}'"
        endpoints = graph.call('topic_endpoints', topic=topic)
    end = '\n\n' if args.verbose else '\n'
    print(f'Type: {types[0] if len(types) == 1 else types}', end=end)
    for title, key in (('Publisher count', 'publishers'),
                       ('Subscription count', 'subscriptions')):
        print(f'{title}: {len(endpoints[key])}', end=end)
        if args.verbose:
            for endpoint in endpoints[key]:
                print(endpoint, end=end)
    return None


VERBS = (
    Verb('echo', "Print a topic's messages", echo.main, echo.args),
    Verb('hz', 'Print the rate at which a topic is published', hz.main, hz.ARGS),
    Verb('info', "Print a topic's type and its publishers and subscriptions", _info, (
        *GRAPH,
        arg('topic_name', help='the topic, e.g. /tau_ref'),
        arg('-v', '--verbose', action='store_true',
            help='each endpoint too: node, type hash, GID and QoS profile'),
    )),
    Verb('list', 'Print the topics of the graph', _list, (
        *GRAPH,
        arg('-t', '--show-types', action='store_true', help="print each topic's type too"),
        arg('-c', '--count-topics', action='store_true', help='print only how many there are'),
        arg('-v', '--verbose', action='store_true',
            help='the published and the subscribed topics, with their endpoint counts'),
        arg('--include-hidden-topics', action='store_true', default=argparse.SUPPRESS,
            help=HIDDEN_TOPICS_HELP),
    )),
    Verb('pub', 'Publish a message on a topic, once or at a rate', pub.main, pub.args),
)
