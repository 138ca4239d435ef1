"""Jitted batch of closed loops with tracking metrics: the sweep's unit of work.

Each setting runs the offline core's closed loop (:func:`mrfob_tools.offline.kernels.
closed_loop`, the same kernel ``simulate`` and ``simulate_batch`` use) and its tracking metrics
are computed in the kernel from tau_ref and tau_e at the ticks, so that a batch returns numbers
only. ``simulate_batch`` itself returns the RMSE and energy summaries of the loop; the static
error and the overshoot need the trajectory, which would be 60,000 ticks x 16 fields per
setting if it left the kernel. The step metrics follow :mod:`mrfob_tools.metrics` exactly
(``step_segments``, ``steady_state_error``, ``overshoot``; a test compares them):

- steps: index ranges over which tau_ref is constant, at least ``min_ticks`` long;
- static error of a step: tau_ref - mean(tau_e) over its last ``fraction``; reported as the
  mean of |.| over the steps [N m];
- overshoot of a step: the largest excess of tau_e beyond the new level, in the step's
  direction, over |tau_ref - tau_e at the step's start| [%]; reported as the mean [%].

Numba caches of this module are not invalidated when ``closed_loop`` changes: delete
``__pycache__/*.nbi, *.nbc`` after editing the offline kernels.
"""

from __future__ import annotations

import math

from numba import get_thread_id, njit, prange
import numpy as np

from mrfob_control.core.compensation import N_CTRL_STATE
from mrfob_tools.offline.kernels import closed_loop

__all__ = ['METRICS', 'N_METRICS', 'sweep_kernel', 'step_metrics']

METRICS = ('rmse', 'static_error', 'overshoot', 'max_abs_tau_e', 'min_eps_frc')
N_METRICS = len(METRICS)


@njit(cache=True)
def step_metrics(r, y, min_ticks, fraction):
    """Return (mean |static error| [N m], mean overshoot [%], number of steps) of y tracking r.

    Steps are the runs of constant r of at least ``min_ticks`` samples (NaN means: no step).
    """
    n = r.shape[0]
    sum_ess = 0.0
    sum_os = 0.0
    n_steps = 0
    n_os = 0
    i0 = 0
    while i0 < n:
        i1 = i0 + 1
        while i1 < n and r[i1] == r[i0]:
            i1 += 1
        if i1 - i0 >= min_ticks:
            m = max(1, int(round(fraction * (i1 - i0))))
            mean = 0.0
            for i in range(i1 - m, i1):
                mean += y[i]
            sum_ess += abs(r[i0] - mean / m)
            n_steps += 1
            size = r[i0] - y[i0]
            if abs(size) >= 1e-12:
                sign = 1.0 if size > 0.0 else -1.0
                excess = -math.inf
                for i in range(i0, i1):
                    e = (y[i] - r[i0]) * sign
                    if e > excess:
                        excess = e
                sum_os += 100.0 * max(0.0, excess) / abs(size)
                n_os += 1
        i0 = i1
    ess = sum_ess / n_steps if n_steps else math.nan
    os = sum_os / n_os if n_os else math.nan
    return ess, os, n_steps


@njit(cache=True, parallel=True)
def sweep_kernel(x0, act_p, fr_code, fr_p, env_t, env_p, cp, tau_ref, T, n_sub, coupling,
                 delay, velocity_given, min_ticks, fraction, buffers):
    """Run one closed loop per row of ``cp`` (prange); return (n, N_METRICS) metrics (METRICS).

    The plant (act_p, fr_p, environment) is the same for every row. ``buffers`` holds one
    (N_FIELDS, len(tau_ref)) trajectory per numba thread, reused from setting to setting (a
    fresh 7.7 MB array per setting costs its page faults each time: 40 % more run time).
    """
    n_sets = cp.shape[0]
    out = np.empty((n_sets, N_METRICS))
    for i in prange(n_sets):
        cs = np.zeros(N_CTRL_STATE)
        rec = buffers[get_thread_id()]
        summary = closed_loop(x0, act_p, fr_code, fr_p, env_t, env_p, cp[i], cs, tau_ref, T,
                              n_sub, coupling, delay, velocity_given, rec)
        ess, os, _ = step_metrics(tau_ref, rec[2], min_ticks, fraction)
        out[i, 0] = summary[0]
        out[i, 1] = ess
        out[i, 2] = os
        out[i, 3] = summary[2]
        out[i, 4] = summary[1]
    return out
