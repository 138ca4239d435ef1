"""Play a bag back onto ROS topics: its serialized messages, with their recorded timing.

What ``ros2 bag play`` does (rosbag2 0.26, Jazzy: ``ros2bag/verb/play.py`` and
``rosbag2_transport/player.cpp``), for the options :class:`PlayOptions` names:

- messages in bag order; the message logged at t is published when (t - t_0) / ``rate`` has
  passed since playback started (t_0: the first message played); ``loop`` starts again from
  the beginning, ``delay`` [s] is slept before each pass;
- ``topics``: only these (default: all); with ``clock_hz`` > 0 the bag's own ``/clock`` is
  not played and ``rosgraph_msgs/Clock`` is published at ``clock_hz`` with the playback time
  t_0 + elapsed * ``rate`` (rclcpp's ClockQoS: best effort, keep last 1);
- QoS per topic as rosbag2's ``publisher_qos_for_topic``: the profile the recorded publishers
  offered when they all agree (reliability, durability), else reliable and volatile; our
  recorder stores no offers, so its bags play reliable;
- ``wait_acked`` [ms] (``--wait-for-all-acked``): at the end, wait for every reliable
  publisher's messages to be acknowledged (0: forever; negative: do not wait).

The messages are published raw: ``Publisher.publish(bytes)`` hands the recorded CDR to rcl's
serialized publish, so nothing is deserialized. They are read from the bag as they are
played (:func:`mrfob_tools.bag.reader.open_bag`, which also plays a bag whose recorder was
killed).

Deviations from rosbag2: history keep last 1000 instead of 10 (a burst played at a high
``rate`` is not overwritten before it is acknowledged); ``wait_matching`` (as ``ros2 topic
pub --wait-matching-subscriptions``): wait until every publisher has that many matched
subscriptions before the first message, because a recorder subscribes only once it has seen
a publisher; no keyboard controls, services, remapping, start offset or playback limits.

This module needs rclpy; the rest of :mod:`mrfob_tools.bag` does not, so it is not imported
by the package.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import importlib
from pathlib import Path
import time

from .errors import BagError
from .info import summarize
from .reader import Bag, open_bag

__all__ = ['BagPlayer', 'PlayOptions', 'PlayResult', 'play_bag']

CLOCK = '/clock'
DEPTH = 1000  # publisher history [messages] (rosbag2: 10)
_MAX_SLEEP = 0.05  # [s] longest sleep between two checks of the stop condition


@dataclass(frozen=True)
class PlayOptions:
    """Options of a playback (names as ``ros2 bag play``'s; see the module docstring)."""

    rate: float = 1.0
    topics: tuple[str, ...] = ()
    loop: bool = False
    clock_hz: float = 0.0  # [Hz] 0: no /clock
    delay: float = 0.0  # [s]
    wait_acked: int = -1  # [ms]
    wait_matching: int = 0  # [subscriptions per publisher]
    node_name: str = 'rosbag2_player'

    def __post_init__(self) -> None:
        """Refuse a rate, clock rate or delay that cannot be played."""
        for name in ('rate', 'clock_hz', 'delay'):
            value = getattr(self, name)
            if not value >= 0 or (name == 'rate' and value == 0):
                msg = f'{name} = {value!r} must be {"> 0" if name == "rate" else ">= 0"}'
                raise ValueError(msg)


@dataclass
class PlayResult:
    """Messages published per topic, passes played, clock messages published."""

    published: dict[str, int] = field(default_factory=dict)
    passes: int = 0
    clock_messages: int = 0


def _message_class(type_name: str):
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _qos(offers):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliability, durability = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
    kinds = {(o.get('reliability'), o.get('durability')) for o in offers}
    if len(kinds) == 1:
        rel, dur = kinds.pop()
        if rel == 'best_effort':
            reliability = ReliabilityPolicy.BEST_EFFORT
        if dur == 'transient_local':
            durability = DurabilityPolicy.TRANSIENT_LOCAL
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH, reliability=reliability,
                      durability=durability)


class BagPlayer:
    """Publishers for the topics of ``bag`` on ``node``, and the playback loop.

    Parameters
    ----------
    node : rclpy Node that owns the publishers.
    bag : opened bag (:func:`mrfob_tools.bag.open_bag`).
    options : :class:`PlayOptions`.
    offers : topic -> offered QoS profiles (metadata v9 dicts), as recorded.
    """

    def __init__(self, node, bag: Bag, options: PlayOptions,
                 offers: dict[str, tuple[dict, ...]] | None = None) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.node = node
        self.bag = bag
        self.options = options
        wanted = set(options.topics) if options.topics else set(bag.topics)
        if options.clock_hz > 0:
            wanted.discard(CLOCK)
        self.publishers = {}
        for name in sorted(wanted & set(bag.topics)):
            msgtype = bag.topics[name].msgtype
            try:
                cls = _message_class(msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                node.get_logger().warning(f'not playing {name}: cannot import {msgtype}: {exc}')
                continue
            self.publishers[name] = node.create_publisher(
                cls, name, _qos((offers or {}).get(name, ())))
        self.clock_publisher = None
        if options.clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            self.clock_publisher = node.create_publisher(
                Clock, CLOCK, QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    def wait_for_subscriptions(self, stop: Callable[[], bool]) -> bool:
        """Wait until each publisher has ``wait_matching`` subscriptions; False if stopped."""
        n = self.options.wait_matching
        if n <= 0:
            return True
        self.node.get_logger().info(f'Waiting for at least {n} matching subscription(s) on '
                                    f'each of {len(self.publishers)} topic(s)...')
        while not all(p.get_subscription_count() >= n for p in self.publishers.values()):
            if stop():
                return False
            time.sleep(0.01)
        return True

    def play(self, stop: Callable[[], bool] = lambda: False) -> PlayResult:
        """Publish the bag's messages (every pass with ``loop``) until done or ``stop()``."""
        result = PlayResult(published=dict.fromkeys(self.publishers, 0))
        if not self.wait_for_subscriptions(stop):
            return result
        while not stop():
            if self.options.delay > 0:
                self.node.get_logger().info(f'Sleep {int(self.options.delay * 1e9)} ns')
                if not self._sleep_until(time.monotonic() + self.options.delay, stop):
                    break
            if not self._play_once(result, stop):
                break
            result.passes += 1
            if not self.options.loop:
                break
        return result

    def _sleep_until(self, when: float, stop: Callable[[], bool],
                     t0: float | None = None, start_ns: int = 0,
                     result: PlayResult | None = None) -> bool:
        """Sleep until monotonic ``when`` [s], publishing /clock meanwhile; False if stopped."""
        while True:
            now = time.monotonic()
            if self.clock_publisher is not None and t0 is not None:
                now = self._publish_clock(now, t0, start_ns, result)
            if now >= when:
                return True
            if stop():
                return False
            wake = min(when, now + _MAX_SLEEP)
            if self.clock_publisher is not None and t0 is not None:
                wake = min(wake, self._next_clock)
            time.sleep(max(0.0, wake - now))

    def _publish_clock(self, now: float, t0: float, start_ns: int,
                       result: PlayResult | None) -> float:
        from rosgraph_msgs.msg import Clock

        if now >= self._next_clock:
            ns = start_ns + int((now - t0) * self.options.rate * 1e9)
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
            self.clock_publisher.publish(msg)
            if result is not None:
                result.clock_messages += 1
            period = 1.0 / self.options.clock_hz
            self._next_clock = max(self._next_clock + period, now)
        return time.monotonic()

    def _play_once(self, result: PlayResult, stop: Callable[[], bool]) -> bool:
        t0, start_ns = 0.0, 0
        for i, (topic, t, data) in enumerate(self.bag.messages(self.publishers)):
            if i == 0:  # the clock starts with the first message read (opening the bag is not
                t0, start_ns = time.monotonic(), t  # part of its timing)
                self._next_clock = t0
            due = t0 + (t - start_ns) * 1e-9 / self.options.rate
            if not self._sleep_until(due, stop, t0, start_ns, result):
                return False
            self.publishers[topic].publish(bytes(data))
            result.published[topic] += 1
        return True

    def wait_for_acknowledgements(self) -> list[str]:
        """Wait ``wait_acked`` ms for each reliable publisher; return the topics timed out."""
        from rclpy.duration import Duration
        from rclpy.qos import ReliabilityPolicy

        if self.options.wait_acked < 0:
            return []
        timeout = Duration(seconds=-1) if self.options.wait_acked == 0 else \
            Duration(nanoseconds=self.options.wait_acked * 1_000_000)
        late = []
        for topic, pub in self.publishers.items():
            if pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE and \
                    not pub.wait_for_all_acked(timeout):
                self.node.get_logger().error(
                    'Timed out while waiting for all published messages to be acknowledged for '
                    f'topic {topic}')
                late.append(topic)
        return late


def play_bag(path: Path | str, options: PlayOptions | None = None, *,
             args: list[str] | None = None) -> PlayResult:
    """Play the bag at ``path`` in a node of its own until done, SIGINT or SIGTERM.

    ``args``: ROS arguments for ``rclpy.init`` (``--ros-args ...``).

    Raises
    ------
    BagError : the bag cannot be read.
    """
    import rclpy
    from mrfob_control.ros.runner import stop_signals

    options = options or PlayOptions()
    bag = open_bag(path)
    offers: dict[str, tuple[dict, ...]] = {}
    try:
        offers = {t.name: t.offered_qos_profiles for t in summarize(path).topics}
    except BagError:  # a recovered bag: no metadata, no recorded offers
        pass
    with stop_signals(args) as stop:
        node = rclpy.create_node(options.node_name)
        try:
            player = BagPlayer(node, bag, options, offers)
            result = player.play(lambda: bool(stop) or not rclpy.ok())
            if not stop:
                player.wait_for_acknowledgements()
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    return result
