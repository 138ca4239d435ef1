"""The timing protocol every node shares: stamps, step indices, QoS, newest-wins and mailboxes.

Two timings (``TIMINGS``):

- ``realtime``: wall-clock timers; each input is the newest sample received
  (:class:`NewestSample`: a sample stamped earlier than the newest one arrived late and is
  dropped, so a burst of delayed messages never replays old values), judged stale by its
  arrival time on this node's own clock, never by its stamp (clocks of other hosts and
  simulation time would make a stamp-based watchdog fire wrongly or never).
- ``lockstep``: simulation time; every message carries the step index k of its stamp
  t_k = k T (:class:`StepClock`), inputs wait in a :class:`StepMailbox` until the step they
  belong to is computed, and a repeated request (a peer re-sends when it waited too long) is
  answered with the same reply (:class:`LastReply`), so a lost message costs time, never a
  different result.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, \
    ReliabilityPolicy

__all__ = [
    'TIMINGS',
    'LastReply',
    'NewestSample',
    'StepClock',
    'StepMailbox',
    'ns_from_stamp',
    'publisher_qos',
    'set_stamp',
    'stamp_from_ns',
    'state_qos',
    'with_liveliness',
]

TIMINGS = ('realtime', 'lockstep')


def state_qos(timing: str, depth: int = 1) -> QoSProfile:
    """QoS of the high-rate state topics.

    realtime: best effort, depth 1 — a late sample is worthless, the newest one is what counts
    (``depth``: more, for a reader that adds up every sample while it uses the newest).
    lockstep: reliable with some depth — every sample of every step must arrive, in order.
    """
    if timing == 'lockstep':
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def publisher_qos(timing: str) -> QoSProfile:
    """QoS of the publishers of the high-rate state topics.

    realtime: reliable with a deep history, while the loop's own subscriptions stay best
    effort (:func:`state_qos`, depth 1; the controller's of the states 8, to add up every
    state's torque; a reliable writer matches a best-effort reader and does
    not wait for it): the loop still takes the newest sample, while a reliable reader (the
    recorder) gets every message re-sent that it missed, from the writer's last 0.5 s at
    2 kHz. lockstep: as :func:`state_qos`.
    """
    if timing == 'lockstep':
        return state_qos(timing)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def with_liveliness(qos: QoSProfile, lease: float) -> QoSProfile:
    """Return ``qos`` with AUTOMATIC liveliness and a lease of ``lease`` [s] (0: ``qos``).

    A writer offering a lease L is alive while its process's middleware asserts it at least
    every L; a reader requesting L learns within L that a writer's process died (its
    liveliness_changed event) where a timeout on the data would also fire on a merely late
    writer. DDS matches a writer to a reader only if the offered lease is no longer than the
    requested one (a default writer's is infinite): so the realtime links' writers offer it
    (always compatible), and a reader that requests it (the simulated actuator) says so.
    """
    if lease <= 0.0:
        return qos
    return QoSProfile(history=qos.history, depth=qos.depth, reliability=qos.reliability,
                      durability=qos.durability, liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=lease))


def stamp_from_ns(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def set_stamp(stamp: Time, ns: int) -> None:
    """Write integer nanoseconds into an existing stamp (no new Time object: hot paths)."""
    stamp.sec, stamp.nanosec = int(ns // 1_000_000_000), int(ns % 1_000_000_000)


def ns_from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@dataclass(frozen=True)
class StepClock:
    """Step k <-> time t_k = k T of a loop with period T."""

    period: float  # T [s], as the offline runner computes it (1 / rate)

    @classmethod
    def from_rate(cls, rate_hz: float) -> StepClock:
        """Return the clock of a loop at ``rate_hz`` [Hz]."""
        return cls(1.0 / rate_hz)

    @property
    def period_ns(self) -> int:
        """T rounded to the nanosecond [ns] (the resolution of a stamp)."""
        return round(self.period * 1e9)

    def step(self, stamp: Time) -> int:
        """Index k of the step a message stamped ``stamp`` belongs to."""
        return self.index(ns_from_stamp(stamp))

    def index(self, ns: int) -> int:
        """Index k of the step nearest to time ``ns`` [ns]."""
        return round(ns / self.period_ns)

    def ns(self, k: int) -> int:
        """t_k [ns]."""
        return k * self.period_ns

    def stamp(self, k: int) -> Time:
        """t_k as a stamp."""
        return stamp_from_ns(k * self.period_ns)


class NewestSample:
    """Realtime input: the newest sample by stamp, and when it arrived on this node's clock.

    The caller chooses the clock and unit of ``now`` (monotonic seconds, or the node's clock in
    nanoseconds where arrival is compared with plant time).
    """

    def __init__(self) -> None:
        self.value: Any = None
        self.stamp_ns = -1
        self.arrival = -math.inf

    @property
    def received(self) -> bool:
        """Whether any sample arrived yet."""
        return self.arrival > -math.inf

    def offer(self, stamp: Time, value: Any, now: float) -> bool:
        """Keep ``value`` unless a newer stamp is held (then it arrived late: dropped)."""
        stamp_ns = ns_from_stamp(stamp)
        if stamp_ns < self.stamp_ns:
            return False
        self.value, self.stamp_ns, self.arrival = value, stamp_ns, now
        return True

    def age(self, now: float) -> float:
        """Time since the newest sample arrived, in the unit of ``now`` (inf before the first)."""
        return now - self.arrival


class StepMailbox:
    """Lockstep inputs by step index, waiting until their step is computed."""

    def __init__(self) -> None:
        self._items: dict[int, Any] = {}

    def put(self, k: int, value: Any, first: int) -> bool:
        """Keep ``value`` for step k if k >= ``first`` (an earlier step is done: dropped)."""
        if k < first:
            return False
        self._items[k] = value
        return True

    def __contains__(self, k: object) -> bool:
        """Whether the input of step k is in."""
        return k in self._items

    def pop(self, k: int, default: Any = None) -> Any:
        """Take the input of step k out (``default`` if none)."""
        return self._items.pop(k, default)

    def get(self, k: int, default: Any = None) -> Any:
        """Return the input of step k, left in (``default`` if none)."""
        return self._items.get(k, default)


class LastReply:
    """The reply to the last request, for answering a repeated request identically."""

    def __init__(self) -> None:
        self.step = -1  # step index of the last request answered
        self.reply: Any = None

    def set(self, k: int, reply: Any) -> None:
        """Remember ``reply`` as the answer to step k."""
        self.step, self.reply = k, reply

    def is_repeat(self, k: int) -> bool:
        """Whether step k is the last one answered (a re-sent request)."""
        return k == self.step and self.reply is not None
