"""``ros2 node list|info``: the nodes of the graph, and one node's endpoints."""

from __future__ import annotations

import argparse
import sys

from ros2_pip.graph import open_graph
from ros2_pip.names import absolute, is_hidden_name
from ros2_pip.options import GRAPH, Verb, arg

__all__ = ['VERBS']

SETTLE = 0.2  # [s] info: the node's endpoints must stay the same this long
SHARED_NAME = ('WARNING: Be aware that there are nodes in the graph that share an exact name, '
               'which can have unintended side effects.')


def _list(args: argparse.Namespace) -> None:
    with open_graph(args) as graph:
        graph.discovered(args.spin_time)
        names = sorted(graph.node_names(include_hidden=args.all))
    if args.count_nodes:
        print(len(names))
        return
    if len(set(names)) < len(names):
        print(SHARED_NAME, file=sys.stderr)
    for name in names:
        print(name)


def _entries(entries: list, include_hidden: bool) -> str:
    """``    name: type, type`` lines of one section, sorted; an empty line if there is none."""
    lines = [f'    {name}: {", ".join(types)}' for name, types in sorted(entries)
             if include_hidden or not is_hidden_name(name)]
    return '\n'.join(lines)


def _info(args: argparse.Namespace) -> str | None:
    node = absolute(args.node_name)
    with open_graph(args) as graph:
        if not graph.find_node(node, args, include_hidden=args.include_hidden):
            return f"Unable to find node '{args.node_name}'"
        sections = graph.call('settled_endpoints', node=node, quiet=SETTLE, timeout=2.0)
        count = graph.node_names(include_hidden=True).count(node)
    if count > 1:
        print(f'There are {count} nodes in the graph with the exact name "{node}". '
              'You are seeing information about only one of them.', file=sys.stderr)
    print(node)
    for title, entries in sections.items():
        print(f'  {title}:')
        print(_entries(entries, args.include_hidden))
    return None


VERBS = (
    Verb('info', "Print a node's subscribers, publishers, services and actions", _info, (
        *GRAPH,
        arg('node_name', help='the node, e.g. /controller (the leading / may be left out)'),
        arg('--include-hidden', action='store_true',
            help='also show hidden topics, services and actions'),
    )),
    Verb('list', 'Print the nodes of the graph', _list, (
        *GRAPH,
        arg('-a', '--all', action='store_true', help='hidden nodes too'),
        arg('-c', '--count-nodes', action='store_true', help='print only how many there are'),
    )),
)
