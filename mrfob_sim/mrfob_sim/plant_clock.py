"""Plant time that keeps wall time in real time (no ROS import).

A physical plant does not wait for its simulator's timer: when a timer callback comes late (a
busy machine, a descheduled process), the time in between has still passed. Each realtime tick
therefore integrates every whole RK4 step h that fits into the wall time elapsed since the
plant's time, not one controller period. A stall longer than ``limit`` [s] is integrated up
to the limit only (catching up an arbitrarily long stall would stall the next tick in turn):
the rest is lost, which is counted as an overrun and reported, never silent.
"""

from __future__ import annotations

import math

__all__ = ['MAX_EXTRAPOLATION', 'PlantClock']

# split_extrapolate in real time: a partner's position runs on at its velocity between its
# states for at most this long [s]; beyond, it is held (a lost partner must not run away).
MAX_EXTRAPOLATION = 0.01


class PlantClock:
    """How many RK4 steps of h [s] a realtime tick at wall time ``now_ns`` [ns] integrates."""

    def __init__(self, h: float, limit: float) -> None:
        self.h_ns = round(h * 1e9)
        if self.h_ns <= 0:
            msg = f'h = {h} s is shorter than a nanosecond'
            raise ValueError(msg)
        self.h = h
        self.set_limit(limit)
        self.t_ns: int | None = None  # plant time [ns] on the node's clock
        self.overruns = 0  # ticks that could not catch up
        self.lost_ns = 0  # wall time not integrated [ns]
        self.max_steps = 0  # most steps one tick integrated
        self._window = (0, 0, 0, 0)  # wall ns, plant ns, overruns, lost ns at the last take()

    def set_limit(self, limit: float) -> None:
        """Integrate at most ``limit`` [s] per tick from now on."""
        self.limit_steps = max(1, math.floor(limit / self.h + 1e-9))

    @property
    def started(self) -> bool:
        """Whether the plant's time has started."""
        return self.t_ns is not None

    def start(self, now_ns: int) -> None:
        """Start plant time at wall time ``now_ns``."""
        self.t_ns = int(now_ns)
        self._window = (self.t_ns, self.t_ns, 0, 0)

    def due(self, now_ns: int) -> int:
        """Return the number of steps to integrate now (0: less than a step has elapsed)."""
        n = (int(now_ns) - self.t_ns) // self.h_ns
        if n > self.limit_steps:
            skipped = n - self.limit_steps
            self.overruns += 1
            self.lost_ns += skipped * self.h_ns
            self.t_ns += skipped * self.h_ns
            n = self.limit_steps
        return max(int(n), 0)

    def advance(self, n: int) -> None:
        """Record that n steps were integrated."""
        self.t_ns += n * self.h_ns
        self.max_steps = max(self.max_steps, n)

    def take(self, now_ns: int) -> tuple[float, int]:
        """Return (real-time factor, overruns) since the last take [-]; start a new window.

        The factor is the plant time integrated per wall time elapsed: 1 while the plant keeps
        up, below 1 when overruns lost time.
        """
        wall0, plant0, over0, lost0 = self._window
        integrated = (self.t_ns - plant0) - (self.lost_ns - lost0)
        wall = int(now_ns) - wall0
        self._window = (int(now_ns), self.t_ns, self.overruns, self.lost_ns)
        return (integrated / wall if wall > 0 else 0.0), self.overruns - over0
