"""The range of a positive parameter over which a yes/no test passes: log grid, then bisection.

:func:`~.stability.stable_omega_q` (the loop is stable) and :func:`~.verdicts.jr_margin` (the
port is passive) both ask for the run of values of one parameter, the others fixed, that pass an
exact but opaque test. The test is evaluated on a grid, one run of passing grid points is
chosen, and each end whose neighbour fails is refined by bisection in log x (the scale the
parameters span decades on). scipy's root finders want a sign change of a continuous function,
not a boolean, hence the bisection by hand.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import math

__all__ = ['PassingRun', 'passing_run']


@dataclass(frozen=True)
class PassingRun:
    """One run of grid values that pass, its ends refined."""

    low: float | None  # smallest passing x found; None: the run starts at the grid's start
    high: float | None  # largest passing x found; None: the run reaches the grid's end
    single: bool  # True if the passing grid points form this one run only


def passing_run(test: Callable[[float], bool], grid: Sequence[float], rtol: float, *,
                near: float | None = None) -> PassingRun | None:
    """Return the run of ``grid`` (positive, increasing) where ``test`` passes, ends refined.

    ``test`` is called with ``math.exp(t)`` for every point t it is asked about in log x, the
    grid's included. The run is the first one, or with ``near`` (a value of the grid) the one
    holding it, else the one nearest it in grid points. An end whose neighbour on the grid
    fails is bisected in log x, between the two, until the interval is at most ``rtol`` wide;
    the passing side is returned. None: no grid point passes.
    """
    logs = [math.log(x) for x in grid]

    def ok(log_x: float) -> bool:
        return test(math.exp(log_x))

    flags = [ok(t) for t in logs]
    if not any(flags):
        return None
    runs = []  # (first, last) index of each run of passing grid points
    for i, f in enumerate(flags):
        if f and (i == 0 or not flags[i - 1]):
            runs.append([i, i])
        elif f:
            runs[-1][1] = i
    if near is None:
        i, j = runs[0]
    else:
        own = logs.index(math.log(near))
        i, j = min(runs, key=lambda r: 0 if r[0] <= own <= r[1] else min(abs(own - r[0]),
                                                                            abs(own - r[1])))

    def bisect(fail: float, good: float) -> float:
        while abs(good - fail) > rtol:
            mid = 0.5 * (fail + good)
            if ok(mid):
                good = mid
            else:
                fail = mid
        return math.exp(good)

    low = None if i == 0 else bisect(logs[i - 1], logs[i])
    high = None if j == len(logs) - 1 else bisect(logs[j + 1], logs[j])
    return PassingRun(low, high, len(runs) == 1)
