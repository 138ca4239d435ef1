"""``ros2 node list|info``: the nodes of the graph and the endpoints of one of them.

Copied from ros2cli 0.32 (Jazzy), ``ros2node/verb/list.py`` (``-a/--all``,
``-c/--count-nodes``, sorted full names one per line, the duplicate-names warning on stderr)
and ``ros2node/verb/info.py`` with ``ros2node/api/__init__.py`` (the node's name, then the
sections ``Subscribers:``, ``Publishers:``, ``Service Servers:``, ``Service Clients:``,
``Action Servers:``, ``Action Clients:``, each entry ``    <name>: <type>[, <type>]``, hidden
names only with ``--include-hidden``, ``Unable to find node '<name>'`` with exit status 1, the
warning about several nodes of one name on stderr).

Deviations from ros2cli: no daemon (``ros2_pip.node``): ``list`` spins the whole
``--spin-time``; ``info`` waits for the node (with the node replacements of
``ros2_pip.node.DirectNode``) and then until its endpoints have stayed the same for 0.3 s,
within ``--spin-time``, and accepts a name without the leading ``/`` (ros2cli then says it
cannot find the node).
"""

from __future__ import annotations

import argparse
from collections import namedtuple
import sys
import time

from ros2_pip.node import (
    DirectNode,
    add_arguments as add_node_arguments,
    get_absolute_node_name,
    get_node_names,
    has_duplicates,
    parse_node_name,
)

__all__ = ['DESCRIPTION', 'add_arguments']

DESCRIPTION = 'Various node related sub-commands'
INFO_NONUNIQUE_WARNING_TEMPLATE = (
    'There are {num_nodes} nodes in the graph with the exact name "{node_name}". '
    'You are seeing information about only one of them.'
)
HIDDEN_NODE_PREFIX = '_'
SETTLE = 0.3  # [s] info: the node's endpoints must stay unchanged this long once it is seen

TopicInfo = namedtuple('Topic', ('name', 'types'))


def _is_hidden_name(name: str) -> bool:
    # note, we're assuming the hidden node prefix is the same for other hidden names
    return any(part.startswith(HIDDEN_NODE_PREFIX) for part in name.split('/'))


def _names_and_types(names_and_types, include_hidden: bool) -> list[TopicInfo]:
    return [TopicInfo(name=n, types=t) for n, t in names_and_types
            if include_hidden or not _is_hidden_name(n)]


def print_names_and_types(names_and_types: list[TopicInfo]) -> None:
    """One ``    name: type, type`` line per entry (an empty line when there is none)."""
    print(*[2 * '  ' + s.name + ': ' + ', '.join(s.types) for s in names_and_types], sep='\n')


def _list_main(args: argparse.Namespace):
    with DirectNode(args) as direct:
        node_names = get_node_names(node=direct.node, include_hidden_nodes=args.all)
    if args.count_nodes:
        print(len(node_names))
    elif node_names:
        sorted_names = sorted(n.full_name for n in node_names)
        if has_duplicates(sorted_names):
            print('WARNING: Be aware that there are nodes in the graph that share an exact '
                  'name, which can have unintended side effects.', file=sys.stderr)
        print(*sorted_names, sep='\n')
    return None


def _endpoints(node, node_name: str) -> tuple:
    remote = parse_node_name(node_name)
    return tuple(tuple(sorted(query(remote.name, remote.namespace))) for query in (
        node.get_subscriber_names_and_types_by_node, node.get_publisher_names_and_types_by_node,
        node.get_service_names_and_types_by_node, node.get_client_names_and_types_by_node))


def _settle(direct: DirectNode, node_name: str) -> None:
    """Once the node is seen, spin until its endpoints stay the same for ``SETTLE`` s."""
    if not direct.node_seen:
        return
    last, since = None, time.monotonic()

    def settled() -> bool:
        nonlocal last, since
        try:
            current = _endpoints(direct.node, node_name)
        except Exception:  # noqa: BLE001 (rclpy: the node left the graph meanwhile)
            return True
        if current != last:
            last, since = current, time.monotonic()
        return time.monotonic() - since >= SETTLE

    direct.spin_until(settled, direct.spin_time)


def _info_main(args: argparse.Namespace):
    import rclpy.action

    node_name = get_absolute_node_name(args.node_name)
    with DirectNode(args, target_node=node_name, include_hidden=args.include_hidden) as direct:
        _settle(direct, node_name)
        node = direct.node
        node_names = get_node_names(node=node, include_hidden_nodes=args.include_hidden)
        count = [n.full_name for n in node_names].count(node_name)
        if count > 1:
            print(INFO_NONUNIQUE_WARNING_TEMPLATE.format(num_nodes=count, node_name=node_name),
                  file=sys.stderr)
        if count == 0:
            return f"Unable to find node '{args.node_name}'"
        remote = parse_node_name(node_name)
        hidden = args.include_hidden
        print(node_name)
        sections = (
            ('Subscribers', node.get_subscriber_names_and_types_by_node),
            ('Publishers', node.get_publisher_names_and_types_by_node),
            ('Service Servers', node.get_service_names_and_types_by_node),
            ('Service Clients', node.get_client_names_and_types_by_node),
            ('Action Servers', lambda name, namespace:
                rclpy.action.get_action_server_names_and_types_by_node(node, name, namespace)),
            ('Action Clients', lambda name, namespace:
                rclpy.action.get_action_client_names_and_types_by_node(node, name, namespace)),
        )
        for title, query in sections:
            print(f'  {title}:')
            print_names_and_types(
                _names_and_types(query(remote.name, remote.namespace), hidden))
    return None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``list`` and ``info`` verbs to ``parser``."""
    verbs = parser.add_subparsers(
        title='Commands', metavar='Call `ros2 node <command> -h` for more detailed usage.')

    p = verbs.add_parser('list', help='Output a list of available nodes',
                         description='Output a list of available nodes')
    add_node_arguments(p)
    p.add_argument('-a', '--all', action='store_true',
                   help='Display all nodes even hidden ones')
    p.add_argument('-c', '--count-nodes', action='store_true',
                   help='Only display the number of nodes discovered')
    p.set_defaults(_main=_list_main)

    p = verbs.add_parser('info', help='Output information about a node',
                         description='Output information about a node')
    add_node_arguments(p)
    p.add_argument('node_name', help='Node name to request information')
    p.add_argument('--include-hidden', action='store_true',
                   help='Display hidden topics, services, and actions as well')
    p.set_defaults(_main=_info_main)
