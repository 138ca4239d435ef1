"""A fitted model and its uncertainty: estimates, standard errors, 95 % intervals.

Standard errors come from the Jacobian at the optimum, cov = s^2 (J^T J)^-1 with
s^2 = RSS / (n - p), inflated by the integrated autocorrelation time of the residuals,
tau_int = 1 + 2 sum_k rho_k (summed up to the first negative autocorrelation): the residuals
of filtered, closely spaced samples are correlated, and tau_int is the factor by which that
reduces the number of independent samples (without it the errors would be too small by about
sqrt(tau_int)). Parameters fitted on a log scale (v_s, sigma_0) get their interval as the
exponential of the log-scale interval (asymmetric), and their standard error by the delta
method. The intervals describe measurement noise, not the error of a model that does not
describe the actuator (compare the held-out errors for that, :mod:`.selection`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

__all__ = ['FitResult', 'covariance', 'integrated_autocorrelation']

Z_95 = 1.959963984540054  # two-sided 95 % quantile of the normal distribution

# Unit of each parameter, for tables and files.
UNITS = {'J_m': 'kg m^2', 'f_m': 'N m s/rad', 'f_c': 'N m', 'f_s': 'N m', 'v_s': 'rad/s',
         'sigma_0': 'N m/rad', 'sigma_1': 'N m s/rad', 'tau_0': 'N m'}


def integrated_autocorrelation(resid: np.ndarray, max_lag: int = 200) -> float:
    """Return tau_int = 1 + 2 sum rho_k of ``resid`` (sum stops at the first rho_k <= 0)."""
    r = np.asarray(resid, dtype=float) - np.mean(resid)
    var = float(np.dot(r, r))
    if r.size < 4 or var == 0.0:
        return 1.0
    tau = 1.0
    for k in range(1, min(max_lag, r.size // 2)):
        rho = float(np.dot(r[:-k], r[k:])) / var
        if rho <= 0.0:
            break
        tau += 2.0 * rho
    return tau


def covariance(jac: np.ndarray, resid: np.ndarray) -> tuple[np.ndarray, float]:
    """Return (parameter covariance, tau_int) from the residual Jacobian and the residuals."""
    n, p = jac.shape
    s2 = float(np.dot(resid, resid)) / max(n - p, 1)
    tau = integrated_autocorrelation(resid)
    cov = s2 * tau * np.linalg.pinv(jac.T @ jac)
    return cov, tau


@dataclass(frozen=True)
class FitResult:
    """One fitted friction model (with J_m and the torque offset tau_0).

    ``log_params`` are fitted as log(x): their interval is exp(log x +- 1.96 se_log).
    """

    model: str  # 'viscous', 'coulomb_viscous', 'stribeck' or 'lugre'
    names: tuple[str, ...]  # parameter names, e.g. ('J_m', 'f_c', 'f_m', 'tau_0')
    values: np.ndarray  # estimates (SI units, UNITS)
    cov: np.ndarray  # covariance on the fitted scale (log for log_params)
    rmse: float  # training RMSE of F [N m]
    n: int  # fitted samples
    tau_int: float  # residual correlation factor used in cov
    log_params: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)  # model details (e.g. optimizer status)

    def __getitem__(self, name: str) -> float:
        """Return the estimate of ``name``."""
        return float(self.values[self.names.index(name)])

    def get(self, name: str, default: float = 0.0) -> float:
        """Return the estimate of ``name``, or ``default`` if the model has no such parameter."""
        return self[name] if name in self.names else default

    def se(self, name: str) -> float:
        """Return the standard error of ``name`` (delta method for log-scale parameters)."""
        i = self.names.index(name)
        s = math.sqrt(max(float(self.cov[i, i]), 0.0))
        return s * self[name] if name in self.log_params else s

    def interval(self, name: str) -> tuple[float, float]:
        """Return the 95 % interval of ``name``."""
        i = self.names.index(name)
        s = math.sqrt(max(float(self.cov[i, i]), 0.0))
        x = self[name]
        if name in self.log_params:
            return x * math.exp(-Z_95 * s), x * math.exp(Z_95 * s)
        return x - Z_95 * s, x + Z_95 * s

    def as_dict(self) -> dict:
        """Return estimates, standard errors and intervals as plain numbers (JSON)."""
        return {'model': self.model, 'rmse': self.rmse, 'n': self.n, 'tau_int': self.tau_int,
                'parameters': {n: {'value': self[n], 'se': self.se(n),
                                   'interval_95': list(self.interval(n)),
                                   'unit': UNITS.get(n, '')} for n in self.names},
                **({'extra': self.extra} if self.extra else {})}
