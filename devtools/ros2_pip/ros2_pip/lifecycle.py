"""``ros2 lifecycle nodes|get|list|set``: managed nodes, their states and transitions.

A lifecycle node is one with a service ``<node>/get_state`` of type
``lifecycle_msgs/srv/GetState``. The calls are in ``ros2_pip.calls``: ``change_state`` is
sent once and never again.
"""

from __future__ import annotations

import argparse
import sys

from ros2_pip.errors import GraphError, NodeNotFoundError
from ros2_pip.graph import open_graph
from ros2_pip.names import absolute, is_hidden_name
from ros2_pip.options import GRAPH, HIDDEN_NODES, NODE, Verb, arg

__all__ = ['VERBS', 'lifecycle_nodes']

GET_STATE = 'lifecycle_msgs/srv/GetState'


def _failed_call(node: str, error: GraphError) -> str:
    return f"Exception while calling service of node '{node}': {error}"


def lifecycle_nodes(graph, include_hidden: bool) -> list[str]:
    """Full names of the graph's lifecycle nodes, sorted (hidden ones on request)."""
    managed = {name[:-len('/get_state')] for name, types in graph.call('services')
               if name.endswith('/get_state') and GET_STATE in types
               and (include_hidden or not is_hidden_name(name))}
    return sorted(managed & set(graph.node_names(include_hidden)))


def _node(graph, args: argparse.Namespace) -> str:
    """Return the lifecycle node's full name; raise NodeNotFoundError if it is not in the graph."""
    node = absolute(args.node_name)
    hidden = is_hidden_name(f'{node}/get_state') and not args.include_hidden_nodes
    if hidden or not graph.find_node(node, args, include_hidden=True, service='get_state'):
        raise NodeNotFoundError
    return node


def _nodes(args: argparse.Namespace) -> None:
    with open_graph(args) as graph:
        graph.discovered(args.spin_time)
        names = lifecycle_nodes(graph, args.all)
    if args.count_nodes:
        print(len(names))
    else:
        for name in names:
            print(name)


def _get(args: argparse.Namespace) -> int | str | None:
    with open_graph(args) as graph:
        if args.node_name:
            targets = [_node(graph, args)]
        else:
            graph.discovered(args.spin_time)
            targets = lifecycle_nodes(graph, args.include_hidden_nodes)
        states = {}
        for node in targets:
            try:
                states[node] = graph.call('lifecycle_state', node=node)
            except GraphError as error:
                print(_failed_call(node, error), file=sys.stderr)
                if args.node_name:
                    return 1
    for node, (label, state_id) in states.items():
        prefix = '' if args.node_name else f'{node}: '
        print(f'{prefix}{label} [{state_id}]')
    return None


def _list(args: argparse.Namespace) -> str | None:
    with open_graph(args) as graph:
        node = _node(graph, args)
        try:
            transitions = graph.call('lifecycle_transitions', node=node, every=args.all)
        except GraphError as error:
            return _failed_call(args.node_name, error)
    for label, transition_id, start, goal in transitions:
        print(f'- {label} [{transition_id}]\n\tStart: {start}\n\tGoal: {goal}')
    return None


def _set(args: argparse.Namespace) -> int | str | None:
    with open_graph(args) as graph:
        node = _node(graph, args)
        try:
            available = graph.call('lifecycle_transitions', node=node)
        except GraphError as error:
            return _failed_call(args.node_name, error)
        by_label = [t for t in available if t[0] == args.transition]
        chosen = by_label or [t for t in available if str(t[1]) == args.transition]
        if not chosen:
            return '\n- '.join(['Unknown transition requested, available ones are:',
                                *(f'{label} [{i}]' for label, i, _, _ in available)])
        label, transition_id = chosen[0][:2]
        try:
            made = graph.call('lifecycle_change', node=node, label=label,
                              transition_id=transition_id)
        except GraphError as error:
            print(_failed_call(args.node_name, error), file=sys.stderr)
            return 1  # ros2cli: 0
    if not made:
        print('Transitioning failed', file=sys.stderr)
        return 1  # ros2cli: 0, which leaves scripts only the text to tell
    print('Transitioning successful')
    return None


VERBS = (
    Verb('get', 'Print the state of a lifecycle node, or of every one', _get, (
        *GRAPH,
        arg('node_name', nargs='?', help='the node (default: every lifecycle node)'),
        HIDDEN_NODES,
    )),
    Verb('list', 'Print the transitions a lifecycle node can make', _list, (
        *GRAPH, NODE, HIDDEN_NODES,
        arg('-a', '--all', action='store_true',
            help='every transition of the state machine, not only those from the current state'),
    )),
    Verb('nodes', 'Print the lifecycle nodes of the graph', _nodes, (
        *GRAPH,
        arg('-a', '--all', action='store_true', help='hidden nodes too'),
        arg('-c', '--count-nodes', action='store_true', help='print only how many there are'),
    )),
    Verb('set', 'Make a lifecycle node take a transition', _set, (
        *GRAPH, NODE, HIDDEN_NODES,
        arg('transition', help='the transition, by label (configure) or id (1)'),
    )),
)
