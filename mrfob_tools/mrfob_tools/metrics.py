"""Tracking and energy metrics as plain numpy functions on arrays (offline runs and bags).

All functions take time ``t`` [s], reference ``r`` and response ``y`` (same unit, e.g. N m)
as 1-D arrays of equal length. Step metrics work on step-like references (piecewise constant,
e.g. a square wave): the reference is split into constant segments; each segment is a step
from the response value at its first sample, y[i0], to the new level r1.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    'energy_in',
    'min_eps',
    'overshoot',
    'rmse',
    'settling_time',
    'steady_state_error',
    'step_segments',
    'window',
]


def _arrays(*arrays):
    out = [np.asarray(a, dtype=float) for a in arrays]
    n = out[0].shape
    for a in out:
        if a.ndim != 1 or a.shape != n:
            msg = f'arrays must be 1-D of equal length, got shapes {[x.shape for x in out]}'
            raise ValueError(msg)
    return out


def rmse(x, y=None) -> float:
    """Return sqrt(mean((x - y)^2)) (``y`` omitted: RMS of x); NaN for empty input."""
    x = np.asarray(x, dtype=float)
    d = x if y is None else x - np.asarray(y, dtype=float)
    return float(np.sqrt(np.mean(d * d))) if d.size else float('nan')


def window(t, t0: float, t1: float) -> np.ndarray:
    """Return the boolean mask of samples with t0 <= t < t1."""
    t = np.asarray(t, dtype=float)
    return (t >= t0) & (t < t1)


def step_segments(t, r, min_duration: float = 0.0) -> list[tuple[int, int]]:
    """Return index ranges [i0, i1) over which r is constant, at least ``min_duration`` [s] long.

    A segment's duration is t[i1 - 1] - t[i0] plus one sample period.
    """
    t, r = _arrays(t, r)
    if t.size == 0:
        return []
    change = np.flatnonzero(np.diff(r) != 0.0) + 1
    bounds = np.concatenate(([0], change, [r.size]))
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    out = []
    for i0, i1 in zip(bounds[:-1], bounds[1:], strict=True):
        if t[i1 - 1] - t[i0] + dt >= min_duration:
            out.append((int(i0), int(i1)))
    return out


def steady_state_error(t, r, y, fraction: float = 0.2, min_duration: float = 0.0) -> np.ndarray:
    """Return r1 - mean(y) over the last ``fraction`` of each step segment (one per segment)."""
    t, r, y = _arrays(t, r, y)
    if not 0.0 < fraction <= 1.0:
        msg = f'fraction = {fraction} must be in (0, 1]'
        raise ValueError(msg)
    out = []
    for i0, i1 in step_segments(t, r, min_duration):
        j0 = i1 - max(1, int(round(fraction * (i1 - i0))))
        out.append(r[i0] - float(np.mean(y[j0:i1])))
    return np.asarray(out)


def overshoot(t, r, y, min_duration: float = 0.0) -> np.ndarray:
    """Return the overshoot [%] of each step segment: max excess of y beyond r1 / |r1 - y[i0]|.

    The excess is measured in the direction of the step; 0 if y never passes r1. Segments whose
    step is smaller than 1e-12 give NaN.
    """
    t, r, y = _arrays(t, r, y)
    out = []
    for i0, i1 in step_segments(t, r, min_duration):
        size = r[i0] - y[i0]
        if abs(size) < 1e-12:
            out.append(float('nan'))
            continue
        excess = np.max((y[i0:i1] - r[i0]) * np.sign(size))
        out.append(100.0 * max(0.0, float(excess)) / abs(size))
    return np.asarray(out)


def settling_time(t, r, y, band: float = 0.05, min_duration: float = 0.0) -> np.ndarray:
    """Return the settling time [s] of each step segment into +-band |r1 - y[i0]| around r1.

    Time from the segment start to the last sample outside the band (0 if never outside); NaN
    if y is still outside the band at the end of the segment (never settled).
    """
    t, r, y = _arrays(t, r, y)
    if not band > 0.0:
        msg = f'band = {band} must be > 0'
        raise ValueError(msg)
    out = []
    for i0, i1 in step_segments(t, r, min_duration):
        size = abs(r[i0] - y[i0])
        outside = np.flatnonzero(np.abs(y[i0:i1] - r[i0]) > band * max(size, 1e-12))
        if outside.size == 0:
            out.append(0.0)
        elif outside[-1] == i1 - i0 - 1:
            out.append(float('nan'))
        else:
            out.append(float(t[i0 + outside[-1] + 1] - t[i0]))
    return np.asarray(out)


def energy_in(t, effort, flow) -> float:
    """Return the energy that flowed in through a port, int max(effort flow, 0) dt [J].

    Trapezoid rule over ``t``; what flowed back out is not subtracted. E.g. tau_e [N m] and
    q' [rad/s]: the energy the spring put into the environment (J_e q'' + d_e q' + k_e q =
    tau_e). The net energy would count what the environment gives back, such as the energy
    a switch of k_e stores in its present deflection (Fig. 7 at 15 s: 0.3 J).
    """
    t, effort, flow = _arrays(t, effort, flow)
    return float(np.trapezoid(np.maximum(effort * flow, 0.0), t)) if t.size > 1 else 0.0


def min_eps(eps) -> float:
    """Return min over t of eps_frc(t) = E_frc - E_MR-FOB [J]; >= 0 means passive (eq. 19-20)."""
    eps = np.asarray(eps, dtype=float)
    return float(np.min(eps)) if eps.size else float('nan')
