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
  answered with the same reply (:class:`~mrfob_control.ros.lockstep.LastReply`), so a lost
  message costs time, never a different result (:mod:`mrfob_control.ros.lockstep`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = [
    'PUBLISHER_HISTORY',
    'TIMINGS',
    'NewestSample',
    'Readers',
    'StepClock',
    'StepMailbox',
    'ns_from_stamp',
    'publisher_qos',
    'set_stamp',
    'stamp_from_ns',
    'state_qos',
]

TIMINGS = ('realtime', 'lockstep')
PUBLISHER_HISTORY = 4000  # realtime publishers' history [samples] (see publisher_qos)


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

    realtime: reliable and transient local with a deep history, while the loop's own
    subscriptions stay best effort and volatile (:func:`state_qos`, depth 1; the controller's
    of the states 8, to add up every state's torque; a reliable writer matches a best-effort
    reader and does not wait for it): the loop still takes the newest sample, while a reliable
    reader (the recorder) gets every message re-sent that it missed, and one that asks for
    transient local durability gets the writer's last ``PUBLISHER_HISTORY`` samples when it
    matches (2 s at 2 kHz): a recorder matched a second after the nodes started (discovery)
    still holds their first messages. lockstep: as :func:`state_qos`.
    """
    if timing == 'lockstep':
        return state_qos(timing)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=PUBLISHER_HISTORY,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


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
        return self.offer_ns(ns_from_stamp(stamp), value, now)

    def offer_ns(self, stamp_ns: int, value: Any, now: float) -> bool:
        """:meth:`offer` with the stamp in nanoseconds."""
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


class Readers:
    """Whether a publisher has readers, asked of the middleware at most every ``period`` [s].

    What is published only for whoever listens (ground truth, the exact state of a noisy
    actuator) is not built when nobody does; asking every period would cost a middleware call
    per message, so the answer is refreshed at a slower pace (a new reader is served from its
    next refresh on).
    """

    def __init__(self, publisher, period: float = 0.1) -> None:
        import time

        self._publisher = publisher
        self._period_ns = int(period * 1e9)
        self._monotonic_ns = time.monotonic_ns
        self._next_ns = 0
        self._any = False

    def __bool__(self) -> bool:
        """Return whether the publisher has at least one reader."""
        now = self._monotonic_ns()
        if now >= self._next_ns:
            self._next_ns = now + self._period_ns
            self._any = self._publisher.get_subscription_count() > 0
        return self._any
