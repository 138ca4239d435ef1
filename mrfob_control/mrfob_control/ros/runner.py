"""Spinning nodes: the EventsExecutor loop, quiet signal handling and every node's ``main``."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import contextlib
import functools
import gc
import signal
import sys

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

__all__ = ['destroyed_on_failure', 'run_node', 'spin_nodes', 'stop_signals']


def destroyed_on_failure(init: Callable) -> Callable:
    """Decorate a node's ``__init__``: a node that fails to start leaves nothing behind.

    rclpy creates the rcl node in ``Node.__init__``; an error after it (a bad parameter, a
    refused start-up setting) would leave the node, and whatever publishers, subscriptions and
    timers it made, in the graph for as long as the half-built object lives (a traceback keeps
    it; in a composed process or a test session that is the rest of the run: a recorder there
    saw two types on one topic). The node's own ``destroy_node`` runs (it also takes its tasks
    off a shared real-time timer); where it needs what was never built, the base class's does,
    and a lifecycle node's state machine, which holds the rcl node, goes with it.
    """
    @functools.wraps(init)
    def wrapper(self, *args, **kwargs) -> None:
        try:
            init(self, *args, **kwargs)
        except BaseException:
            if getattr(self, '_Node__node', None) is not None:  # Node.__init__ got that far
                try:
                    self.destroy_node()
                except Exception:  # noqa: BLE001 (a half-built node: its attributes missing)
                    Node.destroy_node(self)
                    machine = getattr(self, '_state_machine', None)
                    if machine is not None:
                        machine.destroy_when_not_in_use()
            raise
    return wrapper


def spin_nodes(nodes: Sequence[Node], until: Callable[[], bool] | None = None,
               timeout_sec: float = 0.05, context=None) -> None:
    """Spin ``nodes`` on one EventsExecutor until ``until()`` is true or the context shuts down.

    The EventsExecutor is rclpy's fastest, and it runs in its own loop,
    ``spin_until_future_complete``: a ``spin_once`` call costs tens of microseconds even with
    nothing to do, more than a period's callbacks, while its blocking ``spin()`` does not serve
    timers or subscriptions in the rclpy 7.1 wheels (docs/pip_install.md). ``until`` and the
    context are looked at every ``timeout_sec`` of steady time by a timer of the first node,
    which ends the loop.
    """
    from rclpy.clock import Clock, ClockType
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future

    context = context or rclpy.get_default_context()
    executor = EventsExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    done = Future()

    def check() -> None:
        if not done.done() and (not context.ok() or (until is not None and until())):
            done.set_result(True)

    timer = nodes[0].create_timer(timeout_sec, check,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME)) \
        if nodes else None
    # What start-up made (modules, nodes, numba dispatchers: ~144k objects in a composed
    # process) is kept for the whole run, yet each full pass of the garbage collector would
    # scan it again: 86-88 ms with every callback of the process stopped, longer than the
    # actuator's command_timeout (benchmarks/bench_gc.py; frozen 0.3 ms). Frozen, a pass
    # scans only what the run itself keeps; unfrozen at the end, so that a process spinning
    # again can free it.
    gc.collect()
    gc.freeze()
    try:
        check()
        while not done.done() and context.ok():
            executor.spin_until_future_complete(done, timeout_sec=1.0)
    finally:
        gc.unfreeze()
        if timer is not None:
            nodes[0].destroy_timer(timer)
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
