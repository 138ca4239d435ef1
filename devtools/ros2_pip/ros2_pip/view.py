"""A process's own view of the ROS graph: one rclpy context and one hidden node.

The graph verbs look through the daemon's view (``ros2_pip.daemon``) or, with
``--no-daemon``, through one of their own; ``topic echo|hz|pub`` subscribe and publish from
one. The graph itself (names, types, endpoints) is kept up to date by the middleware's own
threads; the executor is only needed for service answers and messages.

Why ``rediscover``: Fast DDS 2.14 sends a new participant's first announcement before it
listens, so the running nodes' immediate answers are lost in a part of the runs, and the new
participant then learns of them only at their next periodic announcement, every 3 s
(``benchmarks/bench_cli.py`` prints how long a fresh node takes to see a running one). A
view made with ``rediscover`` that sees no other node after :data:`RESEEK` replaces its
participant, which every running node answers anew.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable

__all__ = ['RESEEK', 'GraphView']

# [s] a view that sees no other node this long after being made gets a new participant;
# one entry per replacement, after the last one it keeps what it has
RESEEK = (0.15, 0.15, 0.15, 0.3)
POLL = 0.01  # [s] period of the graph polls of every wait


class GraphView:
    """An rclpy context with one hidden node (``_ros2cli_<pid>``) and its executor.

    Parameters
    ----------
    name : str, optional
        The node's name; hidden by default, so that lists leave it out.
    use_sim_time : bool
        The node's clock follows /clock.
    rediscover : bool
        Replace the participant while it sees nothing (see the module docstring).
    events : bool
        Use rclpy's EventsExecutor (for 2 kHz subscriptions; driven by :meth:`spin_once`,
        its ``spin()`` does not work in these wheels) instead of the SingleThreadedExecutor.
    signals : bool
        Let rclpy install its signal handlers (False in the daemon, which has its own).

    Attributes
    ----------
    born : float
        ``time.monotonic()`` when the current participant was made: discovery began then.
    cache : dict
        What callers keep on the current node (service clients), guarded by ``lock``.
    """

    def __init__(self, *, name: str | None = None, use_sim_time: bool = False,
                 rediscover: bool = False, events: bool = False, signals: bool = True) -> None:
        import rclpy  # here, not at import: `ros2 run` and the daemon's clients never load it

        self._rclpy = rclpy
        self.name = name or f'_ros2cli_{os.getpid()}'
        self._use_sim_time = use_sim_time
        self._events = events
        self._signals = signals
        self._spinner: threading.Thread | None = None
        self.lock = threading.Lock()
        self._open()
        if rediscover:
            for pause in RESEEK:
                if self.wait(self.sees_others, pause):
                    break
                self._close()
                self._open()

    def _open(self) -> None:
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        rclpy = self._rclpy
        self.context = rclpy.Context()
        options = SignalHandlerOptions.ALL if self._signals else SignalHandlerOptions.NO
        rclpy.init(context=self.context, signal_handler_options=options)
        self.born = time.monotonic()
        node = rclpy.create_node(
            self.name, context=self.context, start_parameter_services=False,
            parameter_overrides=[
                Parameter('use_sim_time', value=self._use_sim_time),
                # its types cost 0.25 s of imports, and no verb is asked for it
                Parameter('start_type_description_service', value=False),
            ])
        if self._events:
            from rclpy.experimental import EventsExecutor as Executor
        else:
            from rclpy.executors import SingleThreadedExecutor as Executor
        executor = Executor(context=self.context)
        executor.add_node(node)
        self.node, self.executor = node, executor
        self.cache: dict = {}

    def _close(self) -> None:
        self.executor.shutdown()
        if self._spinner is not None:
            self._spinner.join(timeout=5.0)
            self._spinner = None
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        self._close()

    def __enter__(self) -> GraphView:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    # ----------------------------------------------------------------------- the graph

    def age(self) -> float:
        """Seconds since the participant was made (how long it has been discovering)."""
        return time.monotonic() - self.born

    def sees_others(self) -> bool:
        """Whether another node's endpoints or name have reached this participant."""
        node = self.node
        return node.count_publishers('/rosout') > 1 or len(node.get_node_names()) > 1

    def wait(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Poll ``condition`` every 10 ms for up to ``timeout`` s; its last value.

        Without a spinning thread the executor is spun meanwhile, so that answers and
        messages are taken while the condition waits for them.
        """
        deadline = time.monotonic() + timeout
        while not condition():
            left = deadline - time.monotonic()
            if left <= 0.0 or not self.context.ok():
                return False
            if self._spinner is None:
                self.executor.spin_once(timeout_sec=min(POLL, left))
            else:
                time.sleep(min(POLL, left))
        return True

    # ----------------------------------------------------------------------- spinning

    def spin_once(self, timeout: float) -> None:
        """Take at most one callback, waiting up to ``timeout`` s for it."""
        self.executor.spin_once(timeout_sec=timeout)

    def spin_in_background(self) -> None:
        """Spin the executor in a thread of its own from now on (the daemon serves threads).

        ``spin()`` sleeps until something arrives (an answer, a new client's guard
        condition) and returns when :meth:`close` shuts the executor down: an idle daemon
        wakes for nothing.
        """
        if self._spinner is not None:
            return
        if self._events:
            raise ValueError("the EventsExecutor's spin() does not work in these wheels")

        def spin() -> None:
            try:
                self.executor.spin()
            except Exception:  # noqa: BLE001 (the context went down under it: nothing to do)
                pass

        self._spinner = threading.Thread(target=spin, name='ros2_pip-spin', daemon=True)
        self._spinner.start()

    def wait_future(self, future, timeout: float) -> bool:
        """Wait up to ``timeout`` s for an rclpy future; whether it is done."""
        return self.wait(future.done, timeout)
