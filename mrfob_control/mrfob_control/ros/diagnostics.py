"""Node health on ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``), once a second.

diagnostic_updater is not on the package index; this is the part of it the nodes need: each
node registers a function returning its statuses (level, name, message, key/values), published
at 1 Hz on the steady clock (so a lockstep node waiting on simulation time still reports), with
the levels a ROS monitor (rqt_robot_monitor, diagnostic_aggregator) understands.
:class:`RateMeter` measures the rate a loop achieves over the last report window.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

__all__ = ['ERROR', 'OK', 'STALE', 'WARN', 'Diagnostics', 'GapMeter', 'RateMeter', 'Status']

OK, WARN, ERROR, STALE = 0, 1, 2, 3


@dataclass
class Status:
    """One diagnostic status: level (OK/WARN/ERROR/STALE), what it is about, values."""

    level: int
    name: str  # shown as '<node>: <name>'
    message: str
    values: Mapping[str, object] = field(default_factory=dict)


class RateMeter:
    """Events per second over the window since the last :meth:`take` (steady clock)."""

    def __init__(self) -> None:
        self._count = 0
        self._since = time.monotonic()

    def tick(self, n: int = 1) -> None:
        """Count ``n`` events."""
        self._count += n

    def take(self) -> tuple[float, int, float]:
        """Return (rate [1/s], events, window [s]) and start a new window."""
        now = time.monotonic()
        window, count = now - self._since, self._count
        self._count, self._since = 0, now
        return (count / window if window > 0 else 0.0), count, window


class GapMeter:
    """Longest time between two arrivals [s]: in the last report window, and ever.

    What a watchdog on arrival time (command_timeout, environment_timeout) must exceed so that
    load does not trip it; ``benchmarks/bench_failsafe.py --timeouts`` collects it.
    """

    def __init__(self) -> None:
        self._last_ns: int | None = None
        self._window = 0
        self.longest = 0.0  # [s] since the first arrival

    def arrive(self, now_ns: int) -> None:
        """Record an arrival at ``now_ns`` [ns] (the node's clock)."""
        if self._last_ns is not None:
            gap = now_ns - self._last_ns
            self._window = max(self._window, gap)
        self._last_ns = now_ns

    def take(self, now_ns: int) -> float:
        """Return the longest gap [s] of the window (the one still open counts) and reset."""
        if self._last_ns is None:
            return 0.0
        gap = max(self._window, now_ns - self._last_ns) * 1e-9
        self._window = 0
        self.longest = max(self.longest, gap)
        return gap


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


class Diagnostics:
    """Publish ``report()``'s statuses for ``node`` on /diagnostics every ``period`` [s]."""

    def __init__(self, node: Node, report: Callable[[], Iterable[Status]],
                 period: float = 1.0, hardware_id: str = '') -> None:
        self._node = node
        self._report = report
        self._hardware_id = hardware_id or node.get_name()
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._timer = node.create_timer(period, self.publish,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def publish(self) -> None:
        """Publish the current statuses now."""
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        prefix = self._node.get_fully_qualified_name().lstrip('/')
        for s in self._report():
            msg.status.append(DiagnosticStatus(
                level=bytes([s.level]), name=f'{prefix}: {s.name}', message=s.message,
                hardware_id=self._hardware_id,
                values=[KeyValue(key=k, value=_fmt(v)) for k, v in s.values.items()]))
        self._pub.publish(msg)
