"""Direct (daemon-less) graph access shared by the graph-using verbs (param, topic, node, bag).

Copied from ros2cli 0.32 (Jazzy): ``ros2cli/node/direct.py`` (hidden ``_ros2cli_<pid>`` node,
``--spin-time``, ``-s/--use-sim-time``), ``ros2cli/node/strategy.py`` (``--no-daemon``) and
``ros2node/api/__init__.py`` (``get_absolute_node_name``, ``parse_node_name``,
``get_node_names``, ``wait_for_node``, ``has_duplicates``).

Deviations from ros2cli:

- There is no ROS 2 daemon, so every command discovers the graph itself through one direct
  node. ``--no-daemon`` is accepted and ignored. ros2cli's ``DirectNode`` always spins for the
  whole ``--spin-time`` (default 0.5 s); here a command that is about one thing (a node, a
  topic with a publisher) spins only until that thing is visible (for at most
  :data:`TARGET_SPIN_TIME` = 5 s unless ``--spin-time`` is given), and a command that lists
  the graph spins the whole ``--spin-time``. Its default, :data:`DEFAULT_SPIN_TIME` = 3.5 s, is
  the discovery bound measured here (``benchmarks/bench_cli.py``, README): a running node answers
  a new participant's first announcement at once, but Fast DDS 2.14 starts receiving only
  after sending that announcement (``RTPSParticipantImpl::enable``), so the answer is lost in
  a quarter to half of the runs and the node is seen only at its next periodic announcement
  (every 3 s). A shorter ``--spin-time`` makes lists faster and possibly incomplete.
- A targeted wait therefore replaces its node (and so its participant, which the running
  nodes answer anew) when it has seen neither its target nor any other node
  :data:`RESTART_AFTER` after making it, up to four times in the first ~0.75 s; then it keeps
  the last node and waits for the periodic announcement until the bound. ros2cli has no such
  retry.
- One ``rclpy`` context and one node serve both discovery and the calls of a command
  (ros2cli creates and shuts down a context for each of its two phases). The hidden node
  does not start the type description service (importing its types takes 0.25 s).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import time
from collections import namedtuple
from collections.abc import Callable, Iterator

__all__ = [
    'DEFAULT_SPIN_TIME',
    'TARGET_SPIN_TIME',
    'DirectNode',
    'NodeName',
    'add_arguments',
    'deferred_interrupt',
    'get_absolute_node_name',
    'get_node_names',
    'has_duplicates',
    'node_is_visible',
    'parse_node_name',
    'wait_for',
    'wait_for_node',
]

DEFAULT_SPIN_TIME = 3.5  # [s] ros2cli: 0.5 (DEFAULT_TIMEOUT); the discovery bound, see above
# [s] the bound of a wait for one node or topic (it ends when that is seen): the node
# replacements (~0.75 s) plus the 3 s announcement period plus margin. At 3.5 s, 1 of 24
# `ros2 param get` of a running node said `Node not found` after 3.8 s (Dec 21; 4.6 s was
# seen once before); lists keep DEFAULT_SPIN_TIME (they always spin it whole).
TARGET_SPIN_TIME = 5.0
POLL_PERIOD = 0.01  # [s] graph polling period while waiting for something to appear
# [s] a targeted wait replaces its node (a new participant) when it has seen nothing this long
# after the node was made: 1st, 2nd, ... replacement; afterwards it keeps the last one
RESTART_AFTER = (0.15, 0.15, 0.15, 0.3)
HIDDEN_NODE_PREFIX = '_'
NODE_NAME_PREFIX = '_ros2cli'

NodeName = namedtuple('NodeName', ('name', 'namespace', 'full_name'))


def _positive_float(value: str) -> float:
    number = float(value)
    if number <= 0.0:
        raise argparse.ArgumentTypeError(f'{value!r} is not a positive number')
    return number


def add_arguments(parser: argparse.ArgumentParser, *, strategy: bool = True) -> None:
    """Add the options of ros2cli's direct node (and, with ``strategy``, ``--no-daemon``)."""
    parser.add_argument(
        '--spin-time', type=_positive_float, default=None,
        help='Spin time in seconds to wait for discovery (there is no daemon here, so this '
             'always applies; a command about one node or topic stops as soon as it is seen) '
             f'(default {DEFAULT_SPIN_TIME:g} s for lists, {TARGET_SPIN_TIME:g} s at most for '
             'one node or topic)')
    parser.add_argument(
        '-s', '--use-sim-time', action='store_true',
        help='Enable ROS simulation time')
    if strategy:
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


def has_duplicates(values: list) -> bool:
    """Whether ``values`` holds any value twice."""
    return len(set(values)) < len(values)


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


def node_is_visible(node, node_name: str, include_hidden_nodes: bool = False) -> bool:
    """Whether ``node_name`` (absolute) is in the graph ``node`` sees."""
    names = get_node_names(node=node, include_hidden_nodes=include_hidden_nodes)
    return node_name in {n.full_name for n in names}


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
    return wait_for(lambda: node_is_visible(node, node_name, include_hidden_nodes), timeout)


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[list[int]]:
    """Turn SIGINT into a flag while a command spins; raise KeyboardInterrupt after the block.

    Yields a list that is non-empty once SIGINT came: the spin loop ends on it. A
    KeyboardInterrupt raised inside a callback is caught by the EventsExecutor, which logs
    "[FATAL] Exception in 'subscriptions' callback" with a trace: Ctrl-C of ``topic echo`` on
    a 2 kHz topic did in 3 of 4 tries, ``topic hz`` in 1 of 8 (Dec 21). ros2cli exits on
    Ctrl-C without a word (status 2: ``signal.SIGINT``, from ``ros2_pip.cli.main``).
    """
    stop: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: stop.append(signum))
    try:
        yield stop
    finally:
        # None: the previous handler was not installed from Python; Python's default then.
        signal.signal(signal.SIGINT, signal.default_int_handler if previous is None
                      else previous)
    if stop:
        raise KeyboardInterrupt


class DirectNode:
    """Context manager owning an ``rclpy`` context and a hidden node for one command.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments; ``spin_time`` [s] and ``use_sim_time`` are read from it.
    node_name : str, optional
        Name of the node (ros2cli: ``_ros2cli_<pid>``, hidden).
    target_node : str, optional
        Absolute name of the node the command is about; the discovery spin stops as soon as it
        is visible (deviation from ros2cli, which always spins the whole ``spin_time``).
    until : callable, optional
        Stop the discovery spin as soon as ``until()`` is true (instead of ``target_node``).
    spin : bool
        False: no discovery spin at all (the command waits for what it needs itself).
    events : bool
        Spin with rclpy's EventsExecutor (driven by ``spin_once``: its ``spin()`` does not work
        in these wheels) instead of the SingleThreadedExecutor, for high-rate subscriptions.
    include_hidden : bool, optional
        Whether ``target_node`` may be hidden (default: ``args.include_hidden_nodes``).

    Attributes
    ----------
    node, context, executor
        The current ones: :meth:`spin_until` with ``restart`` may replace them.
    cache : dict
        Entities a command keeps on the current node (emptied when the node is replaced).
    restarts : int
        How many times the node was replaced.
    node_seen : bool
        Whether the discovery spin ended because ``target_node`` / ``until`` was seen.
    """

    def __init__(self, args: argparse.Namespace, *, node_name: str | None = None,
                 target_node: str | None = None, until: Callable[[], bool] | None = None,
                 spin: bool = True, events: bool = False,
                 include_hidden: bool | None = None) -> None:
        # Imported here so that `ros2 run` never loads rclpy.
        import rclpy

        self._rclpy = rclpy
        self._node_name = node_name or f'{NODE_NAME_PREFIX}_{os.getpid()}'
        self._use_sim_time = bool(getattr(args, 'use_sim_time', False))
        self._events = events
        self.restarts = 0
        self._open()
        given = getattr(args, 'spin_time', None)
        self.spin_time = DEFAULT_SPIN_TIME if given is None else float(given)  # lists
        self.wait_time = TARGET_SPIN_TIME if given is None else float(given)  # one thing
        if until is None and target_node is not None:
            if include_hidden is None:
                include_hidden = bool(getattr(args, 'include_hidden_nodes', False))

            def until() -> bool:
                return node_is_visible(self.node, target_node, include_hidden)
        self.node_seen = False
        if spin:
            self.node_seen = self.spin_until(until, self.wait_time if until is not None
                                             else self.spin_time, restart=until is not None)

    def _open(self) -> None:
        from rclpy.parameter import Parameter

        rclpy = self._rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            self._node_name,
            context=self.context,
            start_parameter_services=False,
            parameter_overrides=[
                Parameter('use_sim_time', value=self._use_sim_time),
                # ros2cli starts it; it costs 0.25 s of imports and no command needs it
                Parameter('start_type_description_service', value=False),
            ],
        )
        if self._events:
            from rclpy.experimental import EventsExecutor

            self.executor = EventsExecutor(context=self.context)
        else:
            self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.cache: dict = {}
        self._opened_at = time.monotonic()

    def _close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)

    def sees_other_nodes(self) -> bool:
        """Whether any other node's endpoints are known (its /rosout publisher, its name).

        Then the running nodes' answers reached this participant (for that node at least),
        and replacing it would only start discovery again.
        """
        return (self.node.count_publishers('/rosout') > 1
                or len(self.node.get_node_names_and_namespaces()) > 1)

    def restart(self) -> None:
        """Replace the context and node by new ones (a new DDS participant)."""
        self._close()
        self._open()
        self.restarts += 1

    def spin_until(self, condition: Callable[[], bool] | None, timeout: float, *,
                   restart: bool = False) -> bool:
        """Spin until ``condition()`` is true (checked every 10 ms) or ``timeout`` [s] passes.

        With ``restart``, a condition still false :data:`RESTART_AFTER` [s] after the current
        node was made, while no other node is seen either, gets a new node (see the module
        docstring), at most that many times; ``condition`` must read ``self.node`` each time.
        Returns the condition's last value (False when there is none: spin the whole time).
        """
        deadline = time.monotonic() + timeout
        while True:
            if condition is not None and condition():
                return True
            now = time.monotonic()
            remaining = deadline - now
            if remaining <= 0.0 or not self.context.ok():
                return False
            if restart and self.restarts < len(RESTART_AFTER) \
                    and now - self._opened_at >= RESTART_AFTER[self.restarts] \
                    and not self.sees_other_nodes():
                self.restart()
                continue
            self.executor.spin_once(timeout_sec=min(POLL_PERIOD, remaining))

    def spin_until_future_complete(self, future, timeout_sec: float | None = None) -> None:
        """Spin this command's executor until ``future`` is done (or ``timeout_sec`` passes)."""
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_sec)

    def spin_once(self, timeout_sec: float) -> None:
        """Process at most one callback, waiting up to ``timeout_sec`` seconds."""
        self.executor.spin_once(timeout_sec=timeout_sec)

    def __enter__(self) -> DirectNode:
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> None:
        self._close()
