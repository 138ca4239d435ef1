"""Metrics on hand-built signals with known values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_tools import metrics as m

T = 1e-3
t = np.arange(0, 4.0, T)
r = np.where(t < 2.0, 1.0, 0.5)


def _first_order(tau):
    """Exact first-order responses to the steps 0 -> 1 (t = 0) and 1 -> 0.5 (t = 2)."""
    y = np.where(t < 2.0, 1 - np.exp(-t / tau), 0.0)
    y2 = (1 - np.exp(-2.0 / tau)) * np.exp(-(t - 2.0) / tau) + 0.5 * (1 - np.exp(-(t - 2.0)
                                                                           / tau))
    return np.where(t < 2.0, y, y2)


def test_rmse():
    """Passes if rmse gives the RMS of a known difference."""
    assert m.rmse([1.0, -1.0, 1.0, -1.0]) == 1.0
    assert m.rmse([3.0, 4.0], [0.0, 0.0]) == pytest.approx(math.sqrt(12.5))


def test_step_segments_and_min_duration():
    """Passes if two segments are found and a one-sample glitch is dropped by min_duration."""
    assert m.step_segments(t, r) == [(0, 2000), (2000, 4000)]
    glitch = r.copy()
    glitch[0] = 0.0
    assert m.step_segments(t, glitch, min_duration=0.1) == [(1, 2000), (2000, 4000)]


def test_settling_time_of_a_first_order_response():
    """Passes if the 5 % settling time of exp(-t/tau) is tau ln(20) within one sample."""
    tau = 0.2
    st = m.settling_time(t, r, _first_order(tau), band=0.05)
    assert st[0] == pytest.approx(tau * math.log(20.0), abs=2 * T)


def test_overshoot_and_steady_state_error():
    """Passes if a response with a known peak and offset gives those numbers."""
    y = np.where(t < 2.0, 1.0 + 0.3 * np.exp(-((t - 0.5) / 0.1) ** 2) - 0.02 * (t > 1.0), 0.5)
    y[0] = 0.0
    ov = m.overshoot(t, r, y)
    assert ov[0] == pytest.approx(30.0, rel=1e-3)
    sse = m.steady_state_error(t, r, y, fraction=0.2)
    assert sse[0] == pytest.approx(0.02, abs=1e-9)
    assert sse[1] == pytest.approx(0.0, abs=1e-12)
    assert math.isnan(m.settling_time(t, r, y + 0.2 * (t > 1.5))[0])  # never settles


def test_min_eps_and_window():
    """Passes if min_eps returns the minimum and window selects [t0, t1)."""
    assert m.min_eps([0.0, 0.2, -0.1, 0.3]) == -0.1
    assert np.sum(m.window(t, 1.0, 2.0)) == 1000


def test_mismatched_arrays_are_rejected():
    """Passes if arrays of different lengths raise ValueError."""
    with pytest.raises(ValueError, match='equal length'):
        m.overshoot(t, r[:-1], r)


def test_energy_in_counts_only_what_flows_in():
    """Passes if int max(sin t, 0) dt over two periods is 4 and a constant power P gives P t."""
    tt = np.linspace(0.0, 4 * math.pi, 40001)
    assert m.energy_in(tt, np.sin(tt), np.ones_like(tt)) == pytest.approx(4.0, rel=1e-6)
    assert m.energy_in(tt, -np.sin(tt), np.ones_like(tt)) == pytest.approx(4.0, rel=1e-6)
    assert m.energy_in(t, np.full(t.size, 2.0), np.full(t.size, 0.5)) == pytest.approx(
        t[-1] - t[0], rel=1e-12)
    assert m.energy_in([0.0], [1.0], [1.0]) == 0.0
