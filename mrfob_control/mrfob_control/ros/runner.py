"""Spinning nodes: the EventsExecutor loop, quiet signal handling and every node's ``main``."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import contextlib
import signal
import sys

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

__all__ = ['run_node', 'spin_nodes', 'stop_signals']


def spin_nodes(nodes: Sequence[Node], until: Callable[[], bool] | None = None,
               timeout_sec: float = 0.05, context=None, batch: int = 4) -> None:
    """Spin ``nodes`` on one EventsExecutor until ``until()`` is true or the context shuts down.

    The EventsExecutor is driven by ``spin_once`` in a loop: its blocking ``spin()`` does not
    serve timers or subscriptions in the rclpy 7.1 wheels, and it is the fastest executor rclpy
    offers (lockstep real-time factor several times that of the SingleThreadedExecutor;
    ``benchmarks/bench_nodes.py``). ``until`` and the context are looked at every ``batch``
    events: each spin_once serves one event (a lockstep period is ~16 of them), and checking
    the context (a lock) after each cost 5 % of a lockstep run's time under cProfile. An end
    is then seen at most ``batch`` events, or ``batch * timeout_sec`` when idle, late.
    """
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    ok = (context or rclpy.get_default_context()).ok
    spin_once = executor.spin_once
    rounds = range(max(1, batch))
    try:
        while ok() and not (until and until()):
            for _ in rounds:
                spin_once(timeout_sec)
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown()


@contextlib.contextmanager
def stop_signals(args=None) -> Iterator[list[int]]:
    """``rclpy.init`` with SIGINT/SIGTERM only recorded; yields the list they are appended to.

    rclpy's own handlers raise KeyboardInterrupt wherever the main thread is, which is mostly
    inside a callback: the EventsExecutor then logs "[FATAL] Exception in 'timers' callback"
    with a half-finished publish on every other Ctrl-C. Recording the signal lets the spin loop
    end between callbacks instead. On exit further signals are ignored: Ctrl-C reaches the
    whole process group and `ros2 run` forwards it once more, and clean-up must finish.
    """
    received: list[int] = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: received.append(signum))
    try:
        yield received
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def run_node(factory: Callable[[], Node], args=None) -> None:
    """Run a node as a ``main``: init, spin until Ctrl-C or shutdown, clean up quietly."""
    with stop_signals(args) as stop:
        _run_node(factory, stop)


def _run_node(factory: Callable[[], Node], stop: list[int]) -> None:
    node = None
    try:
        node = factory()
        # A lockstep actuator with a duration ends the run: its process then exits (status 0).
        spin_nodes([node], until=lambda: bool(stop) or getattr(node, 'finished', False))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterValueException) as exc:
        # Invalid configuration (parameters, presets, a start value out of its range): one
        # line naming it, no traceback.
        print(f'error: {exc}', file=sys.stderr)
        raise SystemExit(2) from None
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
