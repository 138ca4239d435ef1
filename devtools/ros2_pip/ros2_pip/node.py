"""Direct (daemon-less) graph access shared by the ``ros2 param`` verbs.

Copied from ros2cli 0.32 (Jazzy): ``ros2cli/node/direct.py`` (hidden ``_ros2cli_<pid>`` node,
``--spin-time`` default 0.5 s, ``-s/--use-sim-time``), ``ros2cli/node/strategy.py``
(``--no-daemon``) and ``ros2node/api/__init__.py`` (``get_absolute_node_name``,
``parse_node_name``, ``get_node_names``, ``wait_for_node``).

Deviations from ros2cli:

- There is no ROS 2 daemon, so every command discovers the graph itself through one direct
  node. ``--no-daemon`` is accepted and ignored. ros2cli's ``DirectNode`` always spins for the
  whole ``--spin-time``; here the spin ends early as soon as the node the command targets is
  visible (``list`` without a node name still spins the whole ``--spin-time``). Because there is
  no daemon cache, a slow discovery needs a longer ``--spin-time`` / ``--timeout``.
- One ``rclpy`` context and one node serve both discovery and the service calls of a command
  (ros2cli creates and shuts down a context for each of its two phases).
"""

from __future__ import annotations

import argparse
import os
import time
from collections import namedtuple
from collections.abc import Callable

__all__ = [
    'DEFAULT_SPIN_TIME',
    'DirectNode',
    'NodeName',
    'add_arguments',
    'get_absolute_node_name',
    'get_node_names',
    'parse_node_name',
    'wait_for',
    'wait_for_node',
]

DEFAULT_SPIN_TIME = 3.0  # [s] ros2cli: 0.5 (DEFAULT_TIMEOUT); see module docstring
HIDDEN_NODE_PREFIX = '_'
NODE_NAME_PREFIX = '_ros2cli'

NodeName = namedtuple('NodeName', ('name', 'namespace', 'full_name'))


def _positive_float(value: str) -> float:
    number = float(value)
    if number <= 0.0:
        raise argparse.ArgumentTypeError(f'{value!r} is not a positive number')
    return number


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options every graph-using ros2cli verb has (strategy + direct node)."""
    parser.add_argument(
        '--spin-time', type=_positive_float, default=DEFAULT_SPIN_TIME,
        help='Spin time in seconds to wait for discovery (there is no daemon here, so this '
             'always applies) (default %(default)s s)')
    parser.add_argument(
        '-s', '--use-sim-time', action='store_true',
        help='Enable ROS simulation time')
    parser.add_argument(
        '--no-daemon', action='store_true',
        help='Do not spawn nor use an already running daemon (accepted for compatibility: '
             'this implementation never uses a daemon)')


def get_absolute_node_name(node_name: str | None) -> str | None:
    """Prefix ``node_name`` with ``/`` if needed (``None``/empty stays ``None``)."""
    if not node_name:
        return None
    if node_name[0] != '/':
        node_name = '/' + node_name
    return node_name


def parse_node_name(node_name: str) -> NodeName:
    """Split a node name into name, namespace and fully qualified name."""
    full_node_name = node_name
    if not full_node_name.startswith('/'):
        full_node_name = '/' + full_node_name
    namespace, node_basename = full_node_name.rsplit('/', 1)
    if namespace == '':
        namespace = '/'
    return NodeName(node_basename, namespace, full_node_name)


def get_node_names(*, node, include_hidden_nodes: bool = False) -> list[NodeName]:
    """Nodes of the graph as seen by ``node``, hidden ones (``_`` prefix) only on request."""
    return [
        NodeName(
            name=t[0],
            namespace=t[1],
            full_name=t[1] + ('' if t[1].endswith('/') else '/') + t[0])
        for t in node.get_node_names_and_namespaces()
        if include_hidden_nodes or (t[0] and not t[0].startswith(HIDDEN_NODE_PREFIX))
    ]


def wait_for(predicate: Callable[[], bool], timeout: float, period: float = 0.1) -> bool:
    """Poll ``predicate`` every ``period`` s for up to ``timeout`` s (ros2cli.helpers.wait_for)."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(period)


def wait_for_node(node, node_name: str, include_hidden_nodes: bool = False,
                  timeout: float = 1.0) -> bool:
    """Wait up to ``timeout`` seconds until ``node_name`` (absolute) is in the graph."""
    def node_available() -> bool:
        names = get_node_names(node=node, include_hidden_nodes=include_hidden_nodes)
        return node_name in {n.full_name for n in names}

    return wait_for(node_available, timeout)


class DirectNode:
    """Context manager owning an ``rclpy`` context and a hidden node for one command.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments; ``spin_time`` [s] and ``use_sim_time`` are read from it.
    target_node : str, optional
        Absolute name of the node the command is about; the discovery spin stops as soon as it
        is visible (deviation from ros2cli, which always spins the whole ``spin_time``).
    """

    def __init__(self, args: argparse.Namespace, *, target_node: str | None = None) -> None:
        # Imported here so that `ros2 run` never loads rclpy.
        import rclpy
        from rclpy.parameter import Parameter

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            f'{NODE_NAME_PREFIX}_{os.getpid()}',
            context=self.context,
            start_parameter_services=False,
            parameter_overrides=[
                Parameter('use_sim_time', value=bool(getattr(args, 'use_sim_time', False)))
            ],
        )
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        include_hidden = bool(getattr(args, 'include_hidden_nodes', False))
        deadline = time.monotonic() + getattr(args, 'spin_time', DEFAULT_SPIN_TIME)
        while time.monotonic() < deadline:
            if target_node is not None and target_node in {
                n.full_name
                for n in get_node_names(node=self.node, include_hidden_nodes=include_hidden)
            }:
                break
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))

    def spin_until_future_complete(self, future, timeout_sec: float | None = None) -> None:
        """Spin this command's executor until ``future`` is done (or ``timeout_sec`` passes)."""
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_sec)

    def spin_once(self, timeout_sec: float) -> None:
        """Process at most one callback, waiting up to ``timeout_sec`` seconds."""
        self.executor.spin_once(timeout_sec=timeout_sec)

    def __enter__(self) -> DirectNode:
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
