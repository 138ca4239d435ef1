"""What the graph verbs ask: functions of a view with plain-data answers, by name in :data:`OPS`.

They run in the command's own process (``--no-daemon``) or in the daemon, which sends the
answer back as JSON; either way a verb asks ``graph.call('<op>', **arguments)``. Waiting
ones poll the view's graph (kept current by the middleware's threads) every 10 ms.
"""

from __future__ import annotations

import time

from ros2_pip.calls import CALLS
from ros2_pip.errors import GraphError
from ros2_pip.names import full_name, is_hidden_node, split

__all__ = ['OPS']

OPS: dict = dict(CALLS)


def _op(function):
    OPS[function.__name__] = function
    return function


@_op
def age(view) -> float:
    """Seconds the view has been discovering."""
    return view.age()


@_op
def nodes(view) -> list[str]:
    """Full names of the graph's nodes, hidden ones included, one entry per node."""
    return [full_name(n, ns) for n, ns in view.node.get_node_names_and_namespaces()]


@_op
def topics(view, counts: bool = False) -> list[list]:
    """[name, [types]] per topic; with ``counts`` also its publishers and subscribers."""
    node = view.node
    rows = []
    for name, types in node.get_topic_names_and_types():
        row = [name, list(types)]
        if counts:
            row += [node.count_publishers(name), node.count_subscribers(name)]
        rows.append(row)
    return rows


@_op
def services(view) -> list[list]:
    """[name, [types]] per service."""
    return [[name, list(types)] for name, types in view.node.get_service_names_and_types()]


SECTIONS = ('Subscribers', 'Publishers', 'Service Servers', 'Service Clients',
            'Action Servers', 'Action Clients')


@_op
def node_endpoints(view, node: str) -> dict[str, list]:
    """Return a node's endpoints by section of ``ros2 node info``: [name, [types]] each."""
    from rclpy import action

    name, namespace = split(node)
    graph = view.node
    queries = (graph.get_subscriber_names_and_types_by_node,
               graph.get_publisher_names_and_types_by_node,
               graph.get_service_names_and_types_by_node,
               graph.get_client_names_and_types_by_node,
               lambda n, ns: action.get_action_server_names_and_types_by_node(graph, n, ns),
               lambda n, ns: action.get_action_client_names_and_types_by_node(graph, n, ns))
    try:
        return {section: [[e, list(t)] for e, t in query(name, namespace)]
                for section, query in zip(SECTIONS, queries, strict=True)}
    except Exception as error:  # noqa: BLE001 (rclpy: the node left the graph meanwhile)
        raise GraphError(f"Unable to find node '{node}': {error}") from None


@_op
def topic_endpoints(view, topic: str) -> dict[str, list[str]]:
    """Each publisher and subscription of ``topic`` as rclpy prints its endpoint info."""
    graph = view.node
    return {'publishers': [str(i) for i in graph.get_publishers_info_by_topic(topic)],
            'subscriptions': [str(i) for i in graph.get_subscriptions_info_by_topic(topic)]}


@_op
def find_node(view, node: str, include_hidden: bool = False, timeout: float = 0.0,
              service: str | None = None) -> bool:
    """Wait up to ``timeout`` s until ``node`` is in the graph; whether it is.

    It counts as there once its name is listed, or its service ``<node>/<service>`` is
    (the services of a new node often arrive before its name). A hidden node is never found
    without ``include_hidden``.
    """
    if is_hidden_node(node) and not include_hidden:
        return False
    graph = view.node
    wanted = None if service is None else f'{node}/{service}'

    def seen() -> bool:
        if node in nodes(view):
            return True
        return wanted is not None and any(n == wanted for n, _ in
                                          graph.get_service_names_and_types())

    return view.wait(seen, timeout)


@_op
def find_topic(view, topic: str, timeout: float = 0.0) -> list | None:
    """Wait up to ``timeout`` s for ``topic``; its types, None if it is not there."""
    graph = view.node
    found: list = []

    def seen() -> bool:
        found[:] = [types for name, types in graph.get_topic_names_and_types() if name == topic]
        return bool(found)

    if not view.wait(seen, timeout):
        return None
    return list(found[0])


@_op
def settled_endpoints(view, node: str, quiet: float, timeout: float) -> dict[str, list]:
    """:func:`node_endpoints` once they have not changed for ``quiet`` s (``timeout`` at most).

    The endpoints of a node that has just been found arrive one by one.
    """
    last = node_endpoints(view, node)
    since = start = time.monotonic()
    while time.monotonic() - since < quiet and time.monotonic() - start < timeout:
        time.sleep(0.02)
        current = node_endpoints(view, node)
        if current != last:
            last, since = current, time.monotonic()
    return last
