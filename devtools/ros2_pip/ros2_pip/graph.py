"""How the graph verbs talk to the ROS graph: :func:`open_graph` and the :class:`Graph` it gives.

A verb asks ``graph.call(op, **arguments)`` for an op of ``ros2_pip.ops`` and gets plain
data back. The graph is the daemon's (``ros2_pip.daemon``: discovered long ago, its service
clients matched, no ROS library loaded in this process) unless the command says
``--no-daemon`` or the daemon cannot be started; then it is a view of this process's own.
"""

from __future__ import annotations

import argparse
import sys
import time

from ros2_pip.names import is_hidden_node

__all__ = ['DISCOVERY', 'Graph', 'LocalGraph', 'open_graph']

# [s] default --spin-time: how long a new view waits for discovery before it lists. The
# running nodes answer a new participant at their next announcement at the latest, every
# 3 s (ros2_pip.view), and 1 of 24 tries needed 3.8 s from a command's start under load.
DISCOVERY = 3.5


class Graph:
    """The ROS graph as the verbs see it (the ops are in ``ros2_pip.ops``)."""

    def call(self, op: str, **arguments):  # pragma: no cover (abstract)
        """Answer of ``op`` with ``arguments``; raises ``GraphError`` with a sentence."""
        raise NotImplementedError

    def close(self) -> None:
        """Let go of the graph."""

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def discovered(self, spin_time: float | None) -> None:
        """Return once the graph has been discovering ``spin_time`` s (default DISCOVERY)."""
        wait = (DISCOVERY if spin_time is None else spin_time) - self.call('age')
        if wait > 0.0:
            time.sleep(wait)

    def node_names(self, include_hidden: bool = False) -> list[str]:
        """Full names of the nodes (a name twice if two nodes have it), once discovered."""
        return [n for n in self.call('nodes') if include_hidden or not is_hidden_node(n)]

    def find_node(self, node: str, args: argparse.Namespace, *, include_hidden: bool = False,
                  timeout: float = 0.0, service: str | None = None) -> bool:
        """Whether ``node`` is in the graph, waiting for it ``--spin-time`` s at most.

        A node that has just started may reach even an old view only after a while (its new
        participant misses the first answers, ``ros2_pip.view``), so the wait is as long as
        a new view's discovery time, or ``timeout`` if that is longer; it ends when the
        node is seen.
        """
        spin_time = getattr(args, 'spin_time', None)
        wait = max(float(timeout), DISCOVERY if spin_time is None else spin_time)
        return self.call('find_node', node=node, include_hidden=include_hidden, timeout=wait,
                         service=service)


class LocalGraph(Graph):
    """The graph through a view of this process (``--no-daemon``)."""

    def __init__(self, args: argparse.Namespace) -> None:
        from ros2_pip.view import GraphView

        self.view = GraphView(use_sim_time=bool(getattr(args, 'use_sim_time', False)),
                              rediscover=True)

    def call(self, op: str, **arguments):  # noqa: D102
        from ros2_pip.ops import OPS

        return OPS[op](self.view, **arguments)

    def close(self) -> None:  # noqa: D102
        self.view.close()


def open_graph(args: argparse.Namespace) -> Graph:
    """Return the daemon's graph, started if need be; this process's own with ``--no-daemon``."""
    if not getattr(args, 'no_daemon', False):
        from ros2_pip.daemon import connect

        graph = connect(start=True)
        if graph is not None:
            return graph
        from ros2_pip.start import restart_with_site

        # rclpy needs the interpreter's normal start (bin/ros2 skips it where it can)
        restart_with_site([*sys.argv[1:], '--no-daemon'])
    return LocalGraph(args)
