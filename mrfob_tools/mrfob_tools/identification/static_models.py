"""Static friction models fitted with J_m: viscous, Coulomb + viscous, Stribeck (eq. 21).

Regression model on moving samples (theta' != 0), eq. (1) with a torque offset tau_0 [N m] of
the torque sensor or the drive (not friction; estimated so that it does not leak into f_c):

    tau_m - tau_e = J_m theta'' + tau_frc(theta') + tau_0

- ``viscous``:          tau_frc = f_m v
- ``coulomb_viscous``:  tau_frc = f_c sgn(v) + f_m v
- ``stribeck`` (eq. 21): tau_frc = [f_c + (f_s - f_c) exp(-(v / v_s)^2)] sgn(v) + f_m v

The first two are linear in their parameters: linear least squares with the physical bounds
J_m > 0, f_c, f_m >= 0 (``scipy.optimize.lsq_linear``; unbounded where the data are good, the
bounds only keep a poor record from yielding a negative friction).
Eq. (21) is linear in J_m, f_c, f_s, f_m, tau_0 for a given v_s, since
g(v) sgn(v) = f_c (1 - e) sgn(v) + f_s e sgn(v) with e = exp(-(v/v_s)^2): v_s is started from
the best of a logarithmic grid (the others by least squares at each grid value, i.e. variable
projection), then all six are refined together by ``scipy.optimize.least_squares`` with bounds
(J_m > 0, f_c, f_s, f_m >= 0, v_s on a log scale within [1e-5, 1e2] rad/s).
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from mrfob_tools.identification.fit import covariance, FitResult

__all__ = ['PARAMETERS', 'STATIC_MODELS', 'fit_static', 'friction_static', 'predict_static']

STATIC_MODELS = ('viscous', 'coulomb_viscous', 'stribeck')
PARAMETERS = {
    'viscous': ('J_m', 'f_m', 'tau_0'),
    'coulomb_viscous': ('J_m', 'f_c', 'f_m', 'tau_0'),
    'stribeck': ('J_m', 'f_c', 'f_s', 'v_s', 'f_m', 'tau_0'),
}
_LOG_V_S = (np.log(1e-5), np.log(1e2))  # bounds of log v_s [log rad/s]


def friction_static(model: str, p: dict, v: np.ndarray) -> np.ndarray:
    """Return tau_frc(v) [N m] of a static model with parameters ``p`` (ideal sgn)."""
    v = np.asarray(v, dtype=float)
    sgn = np.sign(v)
    if model == 'viscous':
        return p['f_m'] * v
    if model == 'coulomb_viscous':
        return p['f_c'] * sgn + p['f_m'] * v
    e = np.exp(-(v / p['v_s']) ** 2)
    return (p['f_c'] + (p['f_s'] - p['f_c']) * e) * sgn + p['f_m'] * v


def predict_static(fit: FitResult, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Return the model's tau_m - tau_e = J_m a + tau_frc(v) + tau_0 [N m]."""
    p = {n: fit[n] for n in fit.names}
    return p['J_m'] * a + friction_static(fit.model, p, v) + p['tau_0']


def _design(model: str, v: np.ndarray, a: np.ndarray, v_s: float | None = None) -> np.ndarray:
    sgn = np.sign(v)
    one = np.ones_like(v)
    if model == 'viscous':
        return np.column_stack((a, v, one))
    if model == 'coulomb_viscous':
        return np.column_stack((a, sgn, v, one))
    e = np.exp(-(v / v_s) ** 2)
    return np.column_stack((a, (1.0 - e) * sgn, e * sgn, v, one))


def _linear(model: str, v, a, F) -> FitResult:
    X = _design(model, v, a)
    lo = np.zeros(X.shape[1])
    lo[0] = 1e-9  # J_m > 0
    lo[-1] = -np.inf  # tau_0 free
    beta = optimize.lsq_linear(X, F, bounds=(lo, np.inf)).x
    resid = F - X @ beta
    cov, tau = covariance(X, resid)
    return FitResult(model, PARAMETERS[model], beta, cov, float(np.sqrt(np.mean(resid**2))),
                     int(v.size), tau)


def _stribeck(v, a, F, v_s0: float | None) -> FitResult:
    speeds = np.abs(v[v != 0.0])
    if v_s0 is None:
        grid = np.geomspace(max(float(np.min(speeds)), 1e-5), float(np.max(speeds)), 40)
        rss = []
        for vs in grid:
            X = _design('stribeck', v, a, vs)
            beta, *_ = np.linalg.lstsq(X, F, rcond=None)
            rss.append(float(np.sum((F - X @ beta) ** 2)))
        v_s0 = float(grid[int(np.argmin(rss))])
    X = _design('stribeck', v, a, v_s0)
    b0, *_ = np.linalg.lstsq(X, F, rcond=None)
    # x = (J_m, f_c, f_s, log v_s, f_m, tau_0)
    x0 = np.array([b0[0], b0[1], b0[2], np.log(v_s0), b0[3], b0[4]])
    lo = np.array([1e-9, 0.0, 0.0, _LOG_V_S[0], 0.0, -np.inf])
    hi = np.array([np.inf, np.inf, np.inf, _LOG_V_S[1], np.inf, np.inf])
    x0 = np.clip(x0, lo + 1e-12, np.where(np.isfinite(hi), hi - 1e-12, hi))
    sgn = np.sign(v)

    def resid(x):
        e = np.exp(-(v / np.exp(x[3])) ** 2)
        return x[0] * a + (x[1] + (x[2] - x[1]) * e) * sgn + x[4] * v + x[5] - F

    sol = optimize.least_squares(resid, x0, bounds=(lo, hi), x_scale='jac', method='trf')
    cov, tau = covariance(sol.jac, sol.fun)
    values = sol.x.copy()
    values[3] = np.exp(values[3])
    return FitResult('stribeck', PARAMETERS['stribeck'], values, cov,
                     float(np.sqrt(np.mean(sol.fun**2))), int(v.size), tau,
                     log_params=('v_s',), extra={'status': int(sol.status),
                                                 'message': str(sol.message)})


def fit_static(model: str, v: np.ndarray, a: np.ndarray, F: np.ndarray, *,
               v_s0: float | None = None) -> FitResult:
    """Fit ``model`` (one of STATIC_MODELS) to moving samples (v [rad/s] != 0, a, F [N m]).

    ``v_s0`` [rad/s] starts the Stribeck velocity (default: a grid search).
    """
    if model not in STATIC_MODELS:
        msg = f'static model {model!r} is not one of {", ".join(STATIC_MODELS)}'
        raise ValueError(msg)
    if model == 'stribeck':
        return _stribeck(v, a, F, v_s0)
    return _linear(model, v, a, F)
