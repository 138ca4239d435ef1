"""LuGre friction (paper eq. 18) fitted with J_m: the bristle state z simulated over the data.

    tau_frc = sigma_0 z + sigma_1 z' + f_m theta',
    z'      = theta' - sigma_0 |theta'| z / g(theta'),   g(v) = f_c + (f_s - f_c) exp(-(v/v_s)^2)

z is not measured; for given parameters it follows from the measured theta'(t) alone
(:func:`lugre_bristle`, z = 0 at the start of a record, the actuator at rest). Over one sample
interval theta' is taken constant (the mean of its end values), and z' = v - c z with
c = sigma_0 |v| / g(v) is then a linear ODE with the exact solution
z(t + T) = z_ss + (z(t) - z_ss) exp(-c T), z_ss = sgn(v) g(v) / sigma_0. This is written by
hand as a numba kernel because it is the exact, unconditionally stable step of a scalar ODE
driven by data (an explicit integrator would need T << 1 / c, about 2 ms at 1 rad/s with
Table I's sigma_0 and f_c, and scipy's solvers cannot be driven sample by sample at this speed);
g(v) is :func:`mrfob_control.core.friction.stribeck_curve`, the simulator's own kernel.

The model torque is smoothed with the same kernel as the measured F
(:mod:`.signals`), and

    tau_m - tau_e = J_m theta'' + tau_frc + tau_0

is fitted to all valid samples (pre-sliding at low speed is what sigma_0 describes) by
``scipy.optimize.least_squares`` with bounds, started from the Stribeck fit and the best
sigma_0 of a logarithmic grid (sigma_0 and v_s on a log scale: they span decades).
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np
from scipy import optimize

from mrfob_control.core.friction import stribeck_curve
from mrfob_tools.identification.dataset import Dataset
from mrfob_tools.identification.fit import covariance, FitResult

__all__ = ['NAMES', 'fit_lugre', 'lugre_bristle', 'predict_lugre']

NAMES = ('J_m', 'sigma_0', 'sigma_1', 'f_c', 'f_s', 'v_s', 'f_m', 'tau_0')
_LOG = (1, 5)  # sigma_0, v_s are fitted as logs
_LO = np.array([1e-9, math.log(1.0), 0.0, 1e-6, 0.0, math.log(1e-5), 0.0, -np.inf])
_HI = np.array([np.inf, math.log(1e7), 1e3, np.inf, np.inf, math.log(1e2), np.inf, np.inf])


@njit(cache=True)
def lugre_bristle(v, dt, sigma_0, f_c, f_s, v_s):
    """Return (z [rad], z' [rad/s]) at the samples of theta' = v [rad/s] (period dt [s]).

    Exact step over each interval with v held at the mean of its end values; z[0] = 0.
    """
    n = v.shape[0]
    z = np.zeros(n)
    z_dot = np.zeros(n)
    zk = 0.0
    for k in range(n):
        z[k] = zk
        g = stribeck_curve(v[k], f_c, f_s, v_s)
        z_dot[k] = v[k] - sigma_0 * abs(v[k]) * zk / g
        if k + 1 < n:
            vm = 0.5 * (v[k] + v[k + 1])
            gm = stribeck_curve(vm, f_c, f_s, v_s)
            c = sigma_0 * abs(vm) / gm
            if c * dt < 1e-9:
                zk += vm * dt
            else:
                z_ss = vm / c
                zk = z_ss + (zk - z_ss) * math.exp(-c * dt)
    return z, z_dot


def _torque_at(ds: Dataset, p: np.ndarray, select: np.ndarray) -> np.ndarray:
    """Smoothed LuGre torque sigma_0 z + sigma_1 z' + f_m v at the dataset samples ``select``.

    ``p`` holds the natural-scale parameters in the order of NAMES.
    """
    _, s0, s1, fc, fs, vs, fm, _ = p
    out = np.empty(int(np.count_nonzero(select)))
    pos = 0
    for r, sig in enumerate(ds.signals):
        idx = ds.index[select & (ds.record == r)]
        if idx.size == 0:
            continue
        z, zd = lugre_bristle(sig.v, sig.period, s0, fc, fs, vs)
        out[pos:pos + idx.size] = sig.smooth_at(s0 * z + s1 * zd + fm * sig.v, idx)
        pos += idx.size
    return out


def _natural(x: np.ndarray) -> np.ndarray:
    p = x.copy()
    for i in _LOG:
        p[i] = math.exp(x[i])
    return p


def predict_lugre(fit: FitResult, ds: Dataset, select: np.ndarray) -> np.ndarray:
    """Return the model's tau_m - tau_e [N m] at the dataset samples ``select``."""
    p = np.array([fit[n] for n in NAMES])
    return p[0] * ds.a[select] + _torque_at(ds, p, select) + p[7]


def fit_lugre(ds: Dataset, select: np.ndarray, start: dict, *,
              sigma_0: float | None = None, max_nfev: int | None = None) -> FitResult:
    """Fit eq. (18) with J_m and tau_0 to the samples ``select`` of ``ds``.

    ``start`` holds initial J_m, f_c, f_s, v_s, f_m, tau_0 (a Stribeck fit); ``sigma_0`` [N m/rad]
    starts the bristle stiffness (default: the best of a grid from 10 to 1e6 N m/rad);
    ``max_nfev`` limits the iterations (a refit started at a nearby optimum).
    """
    a, F = ds.a[select], ds.F[select]
    base = np.array([start['J_m'], 1.0, 0.0, max(start['f_c'], 1e-3),
                     max(start['f_s'], 1e-3), start['v_s'], start['f_m'], start['tau_0']])

    def resid(x):
        p = _natural(x)
        return p[0] * a + _torque_at(ds, p, select) + p[7] - F

    def x_of(p):
        x = p.copy()
        for i in _LOG:
            x[i] = math.log(p[i])
        return np.clip(x, _LO + 1e-9, np.where(np.isfinite(_HI), _HI - 1e-9, _HI))

    if sigma_0 is None:
        grid = np.geomspace(10.0, 1e6, 16)
        costs = []
        for s0 in grid:
            base[1] = s0
            costs.append(float(np.sum(resid(x_of(base)) ** 2)))
        sigma_0 = float(grid[int(np.argmin(costs))])
    base[1] = sigma_0
    # Tolerances 1e-6: far below the parameters' standard errors (a few 1e-3 relative).
    sol = optimize.least_squares(resid, x_of(base), bounds=(_LO, _HI), x_scale='jac',
                                 method='trf', ftol=1e-6, xtol=1e-6, max_nfev=max_nfev)
    cov, tau = covariance(sol.jac, sol.fun)
    return FitResult('lugre', NAMES, _natural(sol.x), cov,
                     float(np.sqrt(np.mean(sol.fun**2))), int(a.size), tau,
                     log_params=('sigma_0', 'v_s'),
                     extra={'status': int(sol.status), 'nfev': int(sol.nfev),
                            'message': str(sol.message)})
