"""The tune objective, the Pareto front, the choice.

Objective of a setting (all terms in N m, equal weights, smaller is better):

    J = RMSE(tau_err) + mean |static error| + mean overshoot x mean step size

(overshoot as a fraction of the step; the step size of a square wave is its peak-to-peak
amplitude). A reference without steps (sine, chirp) has no static error or overshoot, and J is
the RMSE. The Pareto front is the set of kept settings that no other kept setting beats in all
of: RMSE, static error, overshoot (smaller) and passivity margin (larger). The chosen setting is
the kept one with the smallest J (the paper's setting is among the candidates, so the choice is
never worse than it on the simulated plant).
"""

from __future__ import annotations

import numpy as np

from mrfob_tools.tuning.kernel import METRICS

__all__ = ['objective', 'pareto_front']

_RMSE, _ESS, _OS = METRICS.index('rmse'), METRICS.index('static_error'), \
    METRICS.index('overshoot')


def objective(metrics: np.ndarray, step_size: float) -> np.ndarray:
    """Return J [N m] of each row of ``metrics`` (columns METRICS)."""
    ess = np.nan_to_num(metrics[:, _ESS], nan=0.0)
    os = np.nan_to_num(metrics[:, _OS], nan=0.0)
    return metrics[:, _RMSE] + ess + os / 100.0 * step_size


def pareto_front(metrics: np.ndarray, margin: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """Return a bool mask of the kept rows that are not dominated (module docstring)."""
    cost = np.column_stack([metrics[:, _RMSE], np.nan_to_num(metrics[:, _ESS], nan=0.0),
                            np.nan_to_num(metrics[:, _OS], nan=0.0), -margin])
    idx = np.flatnonzero(kept & np.all(np.isfinite(cost), axis=1))
    c = cost[idx]
    front = np.zeros(metrics.shape[0], dtype=bool)
    for j, row in zip(idx, c, strict=True):
        dominated = np.any(np.all(c <= row, axis=1) & np.any(c < row, axis=1))
        front[j] = not dominated
    return front
