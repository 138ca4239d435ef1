"""``ros2 topic hz TOPIC``: the rate of a topic's messages, printed once per second of them.

Arrival times are taken on the node's clock (ROS time: simulation time with
``--use-sim-time``; the system clock with ``--wall-time``); the rate is 1 / the mean of the
last N intervals (``--window``), printed as ros2cli prints it, the second line after a tab::

    average rate: 50.000
        min: 0.019s max: 0.021s std dev: 0.00042s window: 51
"""

from __future__ import annotations

import argparse
import math
from collections import deque

from ros2_pip.options import OWN_NODE, arg, positive_int
from ros2_pip.own_node import deferred_interrupt, expanded_name, open_view, topic_class, \
    wait_for_publisher

__all__ = ['ARGS', 'RateMeter', 'main']

WINDOW = 10000  # default --window [messages]

ARGS = (
    arg('topic_name', help='the topic, e.g. /tau_ref'),
    arg('-w', '--window', dest='window_size', type=positive_int, default=WINDOW,
        metavar='WINDOW', help='the rate is over the last N intervals (default: %(default)s)'),
    arg('--filter', dest='filter_expr', default=None, metavar='EXPR',
        help='count only messages for which this Python expression of m is true'),
    arg('--wall-time', dest='use_wtime', action='store_true',
        help='time arrivals on the system clock (when /clock is not published)'),
    *OWN_NODE,
)


class RateMeter:
    """Intervals between arrivals [ns] over a sliding window, and the report of them."""

    def __init__(self, window: int) -> None:
        self.intervals: deque[int] = deque(maxlen=window)
        self.last: int | None = None  # arrival of the newest message [ns]
        self.reported: int | None = None  # arrival time of the last report [ns]

    def arrived(self, now: int) -> None:
        """Count a message that arrived at ``now`` [ns]."""
        if now == 0:  # simulation time not started, or restarted
            if self.intervals:
                print('time has reset, resetting counters')
                self.intervals.clear()
            return
        if self.last is not None and now < self.last:  # the clock went back
            self.intervals.clear()
        elif self.last is not None:
            self.intervals.append(now - self.last)
        self.last = now

    def report(self) -> str | None:
        """Return the two lines due once per second of message time, None when none is due."""
        if not self.intervals:
            return None
        if self.reported is None:
            self.reported = self.last
            return None
        if self.last < self.reported + 10**9:
            return None
        self.reported = self.last
        n = len(self.intervals)
        mean = sum(self.intervals) / n
        std = math.sqrt(sum((x - mean) ** 2 for x in self.intervals) / n)
        rate = 1e9 / mean if mean > 0 else 0.0
        return (f'average rate: {rate:.3f}\n\tmin: {min(self.intervals) * 1e-9:.3f}s '
                f'max: {max(self.intervals) * 1e-9:.3f}s std dev: {std * 1e-9:.5f}s '
                f'window: {n}')


def main(options: argparse.Namespace) -> None:
    """Subscribe and print the rate until Ctrl-C."""
    from rclpy.clock import Clock, ClockType
    from rclpy.qos import qos_profile_sensor_data

    expression = options.filter_expr
    keep = None if expression is None else (lambda m: eval(expression))  # noqa: S307
    with open_view(options, events=True) as view:
        topic = expanded_name(view, options.topic_name)
        wait_for_publisher(view, topic, options)
        cls = topic_class(view, topic, options.topic_name)
        if cls is None:
            print(f'WARNING: topic [{options.topic_name}] does not appear to be published yet')
        with deferred_interrupt() as interrupted:
            while cls is None and view.context.ok() and not interrupted:
                view.wait(lambda: False, 0.1)
                cls = topic_class(view, topic, options.topic_name)
            if interrupted or cls is None:
                return
            clock = Clock(clock_type=ClockType.SYSTEM_TIME) if options.use_wtime \
                else view.node.get_clock()
            meter = RateMeter(options.window_size)

            def arrived(msg) -> None:
                if keep is None or keep(msg):
                    meter.arrived(clock.now().nanoseconds)

            view.node.create_subscription(cls, topic, arrived, qos_profile_sensor_data)
            while view.context.ok() and not interrupted:
                view.spin_once(0.1)
                lines = meter.report()
                if lines is not None:
                    print(lines)
