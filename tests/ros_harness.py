"""Launch-free harness: real nodes in this process on one executor, in an isolated context.

Shared by every test folder through the ``ros`` fixture of ``tests/conftest.py``.
"""

from __future__ import annotations

from collections.abc import Callable
import gc
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


class RosHarness:
    """One rclpy context and executor; nodes added here are spun by :meth:`spin_until`.

    :meth:`other_context` adds a second one (its own DDS participant), for nodes that must
    not share a process's in-memory links (an actuator and an environment coupled over
    topics, as in two processes).
    """

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self._executors = {self.context: self.executor}
        self.nodes = []
        # As the nodes' own processes spin (mrfob_control.ros.runner.spin_nodes): what the
        # test process holds is kept out of the collector's full passes, which stop every
        # callback for longer than a real-time test's timeouts (benchmarks/bench_gc.py).
        # No collect first, which would cost each test a full pass; garbage frozen with the
        # rest is freed after close().
        gc.freeze()

    def other_context(self):
        """Return a new context, spun with the first (nodes of it go through :meth:`add`)."""
        context = rclpy.Context()
        rclpy.init(context=context)
        self._executors[context] = SingleThreadedExecutor(context=context)
        return context

    def add(self, node):
        """Add ``node`` to its context's executor (destroyed by :meth:`close`); return it."""
        self.nodes.append(node)
        self._executors[node.context].add_node(node)
        gc.freeze()  # the node, built after the harness, joins what the full passes skip
        return node

    def remove(self, node) -> None:
        """Stop a node mid-run: off the executor and destroyed (its topics go away)."""
        self._executors[node.context].remove_node(node)
        self.nodes.remove(node)
        node.destroy_node()

    def probe(self, topic: str, msg_type, qos, name: str | None = None) -> list:
        """Subscribe ``topic``; return the list that fills with (monotonic time [s], message)."""
        node = self.add(Node(name or f'probe_{topic.strip("/").replace("/", "_")}',
                             context=self.context))
        received = []
        node.create_subscription(msg_type, topic,
                                 lambda m: received.append((time.monotonic(), m)), qos)
        return received

    def spin_until(self, condition: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``condition()`` is true or ``timeout`` [s] passes; return the condition."""
        deadline = time.monotonic() + timeout
        executors = list(self._executors.values())
        wait = 0.005 / len(executors)
        while time.monotonic() < deadline:
            if condition():
                return True
            for executor in executors:
                executor.spin_once(timeout_sec=wait)
        return condition()

    def spin_for(self, duration: float) -> None:
        """Spin for ``duration`` [s]."""
        self.spin_until(lambda: False, timeout=duration)

    def close(self) -> None:
        """Destroy the nodes and shut the contexts down."""
        for node in list(self.nodes):
            self._executors[node.context].remove_node(node)
            node.destroy_node()
        for context, executor in self._executors.items():
            executor.shutdown()
            rclpy.try_shutdown(context=context)
        gc.unfreeze()
