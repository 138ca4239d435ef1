"""Jitted closed loop: controller at period T, plant RK4 sub-steps h = T / n_sub in between.

Per tick k (t_k = k T): read theta_k, theta_dot_k, tau_e,k = k (theta_k - q_k); run
:func:`mrfob_control.core.compensation.controller_step`; apply tau_m[k] (or tau_m[k-1] with the
one-sample delay option) as a zero-order hold over [t_k, t_k + T) with
:func:`mrfob_sim.core.integrator.integrate_period`. E_MR-FOB (eq. 20) accumulates
tau_frc_hat[k] (theta_{k+1} - theta_k), the exact integral of theta_dot times the held
estimate; E_frc (eq. 19) is integrated inside the RK4 state.
"""

from __future__ import annotations

import math

from numba import njit, prange
import numpy as np

from mrfob_control.core.compensation import N_CTRL_STATE, S_HAT, S_THETA_DOT, S_U, \
    controller_step
from mrfob_control.core.friction import friction_torque
from mrfob_control.core.limits import saturate
from mrfob_sim.core.integrator import integrate_period, X_E_FRC, X_Q, X_Q_DOT, X_THETA, \
    X_THETA_DOT, X_Z

# Recorded rows (one column per controller tick).
FIELDS = ('t', 'tau_ref', 'tau_e', 'tau_err', 'tau_m', 'u', 'tau_frc_hat', 'tau_frc', 'theta',
          'theta_dot', 'theta_dot_used', 'q', 'q_dot', 'E_frc', 'E_MRFOB', 'eps_frc')
R = {name: i for i, name in enumerate(FIELDS)}
N_FIELDS = len(FIELDS)
# Summary vector returned by every run.
SUMMARY = ('rmse_tau_err', 'min_eps_frc', 'max_abs_tau_e', 'final_eps_frc')
N_SUMMARY = len(SUMMARY)


@njit(cache=True)
def closed_loop(x0, act_p, fr_code, fr_p, env_t, env_p, cp, cs, tau_ref, T, n_sub, coupling,
                delay, velocity_given, rec):
    """Run the loop over len(tau_ref) ticks; fill ``rec`` (N_FIELDS x N) unless it has 0 columns.

    Returns the summary vector (layout SUMMARY). x0: initial plant state; act_p, fr_p, env_p:
    parameter vectors; env_t: switch times [s]; cp, cs: controller parameters and state.
    """
    n = tau_ref.shape[0]
    record = rec.shape[1] > 0
    x = x0.copy()
    h = T / n_sub
    k_spring = act_p[1]
    tau_max = act_p[2]
    e_mrfob = 0.0
    sum_sq = 0.0
    min_eps = math.inf
    max_tau_e = 0.0
    eps = 0.0
    tau_prev = 0.0
    ienv = 0
    n_env = env_t.shape[0]
    for k in range(n):
        t = k * T
        while ienv + 1 < n_env and t >= env_t[ienv + 1] - 1e-6 * T:
            ienv += 1
        theta = x[X_THETA]
        theta_dot = x[X_THETA_DOT]
        tau_e = k_spring * (theta - x[X_Q])
        tau_m = controller_step(cp, cs, tau_ref[k], tau_e, theta, theta_dot, velocity_given, T,
                                0.0, False, T)
        applied = saturate(tau_prev if delay else tau_m, tau_max)
        tau_prev = tau_m
        hat = cs[S_HAT]
        eps = x[X_E_FRC] - e_mrfob
        err = tau_ref[k] - tau_e
        sum_sq += err * err
        if eps < min_eps:
            min_eps = eps
        if abs(tau_e) > max_tau_e:
            max_tau_e = abs(tau_e)
        if record:
            rec[0, k] = t
            rec[1, k] = tau_ref[k]
            rec[2, k] = tau_e
            rec[3, k] = err
            rec[4, k] = applied
            rec[5, k] = cs[S_U]
            rec[6, k] = hat
            rec[7, k] = friction_torque(fr_code, fr_p, theta_dot, x[X_Z], applied - tau_e)
            rec[8, k] = theta
            rec[9, k] = theta_dot
            rec[10, k] = cs[S_THETA_DOT]
            rec[11, k] = x[X_Q]
            rec[12, k] = x[X_Q_DOT]
            rec[13, k] = x[X_E_FRC]
            rec[14, k] = e_mrfob
            rec[15, k] = eps
        integrate_period(x, applied, act_p, fr_code, fr_p, env_p[ienv, 0], env_p[ienv, 1],
                         env_p[ienv, 2], h, n_sub, coupling)
        e_mrfob += hat * (x[X_THETA] - theta)
    out = np.empty(N_SUMMARY)
    out[0] = math.sqrt(sum_sq / max(n, 1))
    out[1] = min_eps
    out[2] = max_tau_e
    out[3] = eps
    return out


@njit(cache=True, parallel=True)
def closed_loop_batch(x0, act_p, fr_code, fr_p, env_t, env_p, cp, tau_ref, T, n_sub, coupling,
                      delay, velocity_given):
    """Run len(cp) independent loops in parallel (prange); row i uses act_p[i], fr_p[i], cp[i].

    Nothing is recorded; returns the (n_sets, N_SUMMARY) summaries.
    """
    n_sets = cp.shape[0]
    out = np.empty((n_sets, N_SUMMARY))
    for i in prange(n_sets):
        cs = np.zeros(N_CTRL_STATE)
        rec = np.empty((N_FIELDS, 0))
        out[i, :] = closed_loop(x0, act_p[i], fr_code, fr_p[i], env_t, env_p, cp[i], cs,
                                tau_ref, T, n_sub, coupling, delay, velocity_given, rec)
    return out
