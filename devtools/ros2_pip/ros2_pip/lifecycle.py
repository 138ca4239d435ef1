"""``ros2 lifecycle nodes|get|list|set`` over the lifecycle_msgs services of managed nodes.

Copied from ros2cli 0.32 (Jazzy), ``ros2lifecycle``:

- ``api/__init__.py``: a lifecycle node is a node of the graph that has a service
  ``<node>/get_state`` of type ``lifecycle_msgs/srv/GetState`` (hidden services only with
  ``--include-hidden-nodes``); the calls of ``get_state``, ``get_available_transitions``,
  ``get_transition_graph`` and ``change_state``, each answer or exception kept per node, and
  transitions filtered by start state when one is given.
- ``verb/nodes.py``: ``-a/--all``, ``-c/--count-nodes``, the sorted full names one per line.
- ``verb/get.py``: ``get [node_name] [--include-hidden-nodes]``, ``<label> [<id>]`` (e.g.
  ``active [3]``), ``<node>: <label> [<id>]`` for every lifecycle node when no node is named,
  ``Exception while calling service of node '<node>': <e>`` on stderr (exit status 1 when a
  node was named).
- ``verb/list.py``: ``list node_name [--include-hidden-nodes] [-a/--all]``, the transitions
  available now (``-a``: the whole transition graph) as ``- <label> [<id>]`` followed by a
  tab and ``Start: <label>``, a tab and ``Goal: <label>`` on two more lines.
- ``verb/set.py``: ``set node_name transition [--include-hidden-nodes]``, the transition by
  label first, then by id; ``Unknown transition requested, available ones are:`` with one
  ``- <label> [<id>]`` line per available transition (exit status 1);
  ``Transitioning successful`` on stdout.
- All verbs: ``Node not found`` with exit status 1, and ros2cli's help texts (the first line
  of each verb's docstring).

Deviations from ros2cli:

- No daemon (``ros2_pip.node``): ``nodes`` and ``get`` without a node spin the whole
  ``--spin-time`` (3.5 s by default); ``get``, ``list`` and ``set`` of one node stop waiting
  as soon as its ``get_state`` service (of type GetState) is visible, with the node
  replacements of ``ros2_pip.node.DirectNode``, and otherwise say ``Node not found`` after
  ``--spin-time`` (5 s by default for this wait: ``ros2_pip.node.TARGET_SPIN_TIME``; at once
  for a hidden name without ``--include-hidden-nodes``). Visible means that this command's
  GetState client has matched the node's server (ros2cli looks for the service in the graph
  and also needs the node's name, which often appears after the services).
  The service clients are made before that wait and reused, so that the node has matched
  them when the first request goes out (ros2cli makes them after its discovery).
- ``set``: ``Transitioning failed`` (stderr) and an exception of the call exit with status 1
  (ros2cli prints them and exits 0, so only the text tells a refused transition apart).
- ros2cli waits forever for the services and their answers. Here a node whose service is not
  ready within 5 s gets ``Could not reach service <service>``; ``get_state``,
  ``get_available_transitions`` and ``get_transition_graph`` are sent again every 1 s
  without an answer (they change nothing) and ``change_state`` is sent once; without an
  answer within 10 s of the first request the node's result is ``No answer from service
  <service> within 10 s`` (for ``change_state`` the transition may still have been made).
  Printed as ros2cli prints an exception of the call (``get``, ``set``) or as the command's
  one-line error (``list``); exit status 1.
- Left out: ros2cli's argcomplete completers.
"""

from __future__ import annotations

import argparse
import sys
import time

from ros2_pip.node import (
    DirectNode,
    POLL_PERIOD,
    add_arguments as add_node_arguments,
    get_absolute_node_name,
    get_node_names as get_all_node_names,
)

__all__ = [
    'DESCRIPTION',
    'add_arguments',
    'call_change_states',
    'call_get_available_transitions',
    'call_get_states',
    'call_get_transition_graph',
    'get_node_names',
]

DESCRIPTION = 'Various lifecycle related sub-commands'
GET_STATE_TYPE = 'lifecycle_msgs/srv/GetState'
SERVICE_WAIT_TIMEOUT = 5.0  # [s] for a node's service to be ready (ros2cli: forever)
SERVICE_RESEND = 1.0  # [s] without an answer, send a request that changes nothing again
SERVICE_CALL_TIMEOUT = 10.0  # [s] after the first request: no answer (ros2cli: forever)

# service name -> (lifecycle_msgs.srv type name, whether a request may be sent twice)
_SERVICES = {
    'get_state': ('GetState', True),
    'get_available_transitions': ('GetAvailableTransitions', True),
    'get_transition_graph': ('GetAvailableTransitions', True),
    'change_state': ('ChangeState', False),
}


# --------------------------------------------------------------------------- api


def _service_names_and_types(node, include_hidden_services: bool) -> list:
    """ros2service.api.get_service_names_and_types."""
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

    service_names_and_types = node.get_service_names_and_types()
    if not include_hidden_services:
        service_names_and_types = [
            (n, t) for (n, t) in service_names_and_types if not topic_or_service_is_hidden(n)]
    return service_names_and_types


def _has_lifecycle(node_name: str, service_names_and_types) -> bool:
    return any(service_name == f'{node_name}/get_state' and GET_STATE_TYPE in service_types
               for service_name, service_types in service_names_and_types)


def get_node_names(*, node, include_hidden_nodes: bool = False) -> list:
    """Return the lifecycle nodes of the graph (``NodeName`` tuples, as ros2lifecycle.api)."""
    node_names = get_all_node_names(node=node, include_hidden_nodes=include_hidden_nodes)
    service_names_and_types = _service_names_and_types(node, include_hidden_nodes)
    return [n for n in node_names if _has_lifecycle(n.full_name, service_names_and_types)]


def _client(direct: DirectNode, node_name: str, service: str):
    """Return the command's one client of ``<node_name>/<service>`` (made once per node)."""
    import lifecycle_msgs.srv

    clients = direct.cache.setdefault('lifecycle_clients', {})
    key = (node_name, service)
    if key not in clients:
        srv_type = getattr(lifecycle_msgs.srv, _SERVICES[service][0])
        clients[key] = direct.node.create_client(srv_type, f'{node_name}/{service}')
    return clients[key]


def _call(direct: DirectNode, service: str, requests: dict) -> dict:
    """Send ``requests[node_name]`` to each node's ``service``; its response or an exception.

    Each request goes out as soon as its service is ready (5 s at most), is sent again every
    ``SERVICE_RESEND`` without an answer when the service changes nothing, and gets a
    ``RuntimeError`` without an answer ``SERVICE_CALL_TIMEOUT`` after it was first sent.
    """
    resend = _SERVICES[service][1]
    clients = {name: _client(direct, name, service) for name in requests}
    futures: dict[str, list] = {}
    first_sent: dict[str, float] = {}
    results: dict = {}
    start = time.monotonic()
    while len(results) < len(requests):
        now = time.monotonic()
        for name, client in clients.items():
            if name in results:
                continue
            done = [f for f in futures.get(name, ()) if f.done()]
            if done:
                # rclpy's Future.result() raises the exception of a failed call
                exception = done[0].exception()
                results[name] = exception if exception is not None else done[0].result()
            elif name not in futures:
                if client.service_is_ready():
                    futures[name] = [client.call_async(requests[name])]
                    first_sent[name] = now
                elif now - start >= SERVICE_WAIT_TIMEOUT:
                    results[name] = RuntimeError(f'Could not reach service {name}/{service}')
            elif now - first_sent[name] >= SERVICE_CALL_TIMEOUT:
                results[name] = RuntimeError(
                    f'No answer from service {name}/{service} within '
                    f'{SERVICE_CALL_TIMEOUT:g} s')
            elif resend and now - first_sent[name] >= SERVICE_RESEND * len(futures[name]):
                futures[name].append(client.call_async(requests[name]))
        if len(results) < len(requests):
            direct.spin_once(timeout_sec=POLL_PERIOD)
    return results


def call_get_states(*, node: DirectNode, node_names) -> dict:
    """Return the current ``lifecycle_msgs/msg/State`` (or the exception) of each node."""
    from lifecycle_msgs.srv import GetState

    responses = _call(node, 'get_state', {n: GetState.Request() for n in node_names})
    return {n: r if isinstance(r, Exception) else r.current_state
            for n, r in responses.items()}


def call_get_available_transitions(*, node: DirectNode, states: dict) -> dict:
    """Return the transitions available now (``TransitionDescription`` list, or exception)."""
    return _call_get_transitions(node, states, 'get_available_transitions')


def call_get_transition_graph(*, node: DirectNode, states: dict) -> dict:
    """Return all transitions (``TransitionDescription`` list, or the exception) per node."""
    return _call_get_transitions(node, states, 'get_transition_graph')


def _call_get_transitions(node: DirectNode, states: dict, service_name: str) -> dict:
    """Return each node's transitions, only those from ``states[node]`` unless it is None."""
    from lifecycle_msgs.srv import GetAvailableTransitions

    responses = _call(node, service_name,
                      {n: GetAvailableTransitions.Request() for n in states})
    transitions = {}
    for node_name, response in responses.items():
        if isinstance(response, Exception):
            transitions[node_name] = response
            continue
        transitions[node_name] = [
            t for t in response.available_transitions
            if states[node_name] is None or t.start_state == states[node_name]]
    return transitions


def call_change_states(*, node: DirectNode, transitions: dict) -> dict:
    """Return the success flag (or the exception) of each node's requested ``Transition``."""
    from lifecycle_msgs.srv import ChangeState

    requests = {n: ChangeState.Request(transition=t) for n, t in transitions.items()}
    responses = _call(node, 'change_state', requests)
    return {n: r if isinstance(r, Exception) else r.success for n, r in responses.items()}


# --------------------------------------------------------------------------- helpers


def _find_node(args: argparse.Namespace, services: tuple[str, ...]) -> tuple:
    """Open the direct node and wait for the lifecycle node ``args.node_name``.

    Returns the direct node and the absolute name, ``None`` when no ``get_state`` server of
    the node was matched within ``--spin-time`` (a GetState client matches only a GetState
    server; the graph's service list would also show this command's own clients), or at once
    when that service is hidden and hidden nodes are not asked for. The clients of
    ``services`` are made on each (possibly replaced) node before the wait ends, for the calls
    that follow.
    """
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

    node_name = get_absolute_node_name(args.node_name)
    direct = DirectNode(args, spin=False)
    if not args.include_hidden_nodes and topic_or_service_is_hidden(f'{node_name}/get_state'):
        return direct, None

    def found() -> bool:  # reads direct.node anew: the wait may replace it
        for service in services:
            _client(direct, node_name, service)
        return _client(direct, node_name, 'get_state').service_is_ready()

    if not direct.spin_until(found, direct.wait_time, restart=True):
        return direct, None
    return direct, node_name


def _add_node_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('node_name', help='Name of the ROS node')


def _add_hidden_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        '--include-hidden-nodes', action='store_true',
        help='Consider hidden nodes as well')


# --------------------------------------------------------------------------- verbs


def _nodes_main(args: argparse.Namespace):
    with DirectNode(args) as direct:
        node_names = get_node_names(node=direct.node, include_hidden_nodes=args.all)

    if args.count_nodes:
        print(len(node_names))
    elif node_names:
        # Ensure deterministic node name ordering
        print(*sorted({n.full_name for n in node_names}), sep='\n')
    return None


def _get_main(args: argparse.Namespace):
    if args.node_name:
        direct, node_name = _find_node(args, ('get_state',))
    else:
        direct, node_name = DirectNode(args), None
    with direct:
        if args.node_name:
            if node_name is None:
                return 'Node not found'
            nodes_to_query = [node_name]
        else:
            nodes_to_query = {n.full_name for n in get_node_names(
                node=direct.node, include_hidden_nodes=args.include_hidden_nodes)}

        states = call_get_states(node=direct, node_names=nodes_to_query)

        # output exceptions
        for node_name in sorted(states.keys()):
            state = states[node_name]
            if isinstance(state, Exception):
                print(
                    'Exception while calling service of node '
                    f"'{node_name}': {state}",
                    file=sys.stderr)
                del states[node_name]
                if args.node_name:
                    return 1

        # output current states
        for node_name in sorted(states.keys()):
            state = states[node_name]
            prefix = ''
            if not args.node_name:
                prefix = f'{node_name}: '
            print(prefix + f'{state.label} [{state.id}]')
    return None


def _list_main(args: argparse.Namespace):
    service = 'get_transition_graph' if args.all else 'get_available_transitions'
    direct, node_name = _find_node(args, (service,))
    with direct:
        if node_name is None:
            return 'Node not found'
        if args.all:
            transitions = call_get_transition_graph(node=direct, states={node_name: None})
        else:
            transitions = call_get_available_transitions(
                node=direct, states={node_name: None})
        transitions = transitions[node_name]
        if isinstance(transitions, Exception):
            return 'Exception while calling service of node ' \
                f"'{args.node_name}': {transitions}"
        for t in transitions:
            print(
                f'- {t.transition.label} [{t.transition.id}]\n'
                f'\tStart: {t.start_state.label}\n'
                f'\tGoal: {t.goal_state.label}')
    return None


def _set_main(args: argparse.Namespace):
    direct, node_name = _find_node(args, ('get_available_transitions', 'change_state'))
    with direct:
        if node_name is None:
            return 'Node not found'
        transitions = call_get_available_transitions(node=direct, states={node_name: None})
        transitions = transitions[node_name]
        if isinstance(transitions, Exception):
            return 'Exception while calling service of node ' \
                f"'{args.node_name}': {transitions}"

        # identify requested transition
        for transition in [t.transition for t in transitions]:
            if transition.label == args.transition:
                break
        else:
            for transition in [t.transition for t in transitions]:
                if str(transition.id) == args.transition:
                    break
            else:
                return \
                    'Unknown transition requested, available ones are:' + \
                    ''.join(
                        f'\n- {t.transition.label} [{t.transition.id}]'
                        for t in transitions)

        results = call_change_states(node=direct, transitions={node_name: transition})
        result = results[node_name]

        # output response
        if isinstance(result, Exception):
            print(
                'Exception while calling service of node '
                f"'{args.node_name}': {result}", file=sys.stderr)
            return 1  # ros2cli: exit status 0
        if not result:
            print('Transitioning failed', file=sys.stderr)
            return 1  # ros2cli: exit status 0
        print('Transitioning successful')
    return None


# --------------------------------------------------------------------------- parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``get``/``list``/``nodes``/``set`` verbs to ``parser``."""
    verbs = parser.add_subparsers(
        title='Commands',
        metavar='Call `ros2 lifecycle <command> -h` for more detailed usage.')

    p = verbs.add_parser('get', help='Get lifecycle state for one or more nodes',
                         description='Get lifecycle state for one or more nodes')
    add_node_arguments(p)
    p.add_argument(
        'node_name', nargs='?', help='Name of the ROS node. '
        'If no name is provided, then get the state for all nodes.')
    _add_hidden_argument(p)
    p.set_defaults(_main=_get_main)

    p = verbs.add_parser('list', help='Output a list of available transitions',
                         description='Output a list of available transitions')
    add_node_arguments(p)
    _add_node_argument(p)
    _add_hidden_argument(p)
    p.add_argument(
        '-a', '--all', action='store_true',
        help='Display all existing transitions')
    p.set_defaults(_main=_list_main)

    p = verbs.add_parser('nodes', help='Output a list of nodes with lifecycle',
                         description='Output a list of nodes with lifecycle')
    add_node_arguments(p)
    p.add_argument(
        '-a', '--all', action='store_true',
        help='Display all nodes even hidden ones')
    p.add_argument(
        '-c', '--count-nodes', action='store_true',
        help='Only display the number of nodes discovered')
    p.set_defaults(_main=_nodes_main)

    p = verbs.add_parser('set', help='Trigger lifecycle state transition',
                         description='Trigger lifecycle state transition')
    add_node_arguments(p)
    _add_node_argument(p)
    _add_hidden_argument(p)
    p.add_argument('transition', help='The lifecycle transition')
    p.set_defaults(_main=_set_main)
