"""Fixed-step classical Runge-Kutta (RK4) integration of the actuator-environment plant.

The plant state is one float vector x (layout ``X_*``):
    [theta [rad], theta_dot [rad/s], q [rad], q_dot [rad/s], z [rad], E_frc [J]]
where z is the friction model's internal state (LuGre bristle deflection) and E_frc is the
energy dissipated by friction, eq. (19), integrated with the same RK4 step.

Couplings of the two bodies over one controller period [t_k, t_k + T) (tau_m held, ZOH):

- monolithic (``COUPLING_MONOLITHIC``): one RK4 over the coupled state.
- split: actuator and environment are integrated separately; each sees the spring torque as an
  affine function fixed at t_k, tau_e = c0 + c1 theta + c2 (t - t_k) on the actuator side and
  tau_e = d0 + d1 q + d2 (t - t_k) on the environment side (:func:`split_coefficients`):
  ``COUPLING_SPLIT_HOLD``: the partner's position is held at its t_k value, each side computes
  k (theta - q) itself; ``COUPLING_SPLIT_EXTRAPOLATE``: the partner's position is extrapolated
  linearly from its t_k position and velocity; ``COUPLING_SPLIT_TORQUE``: both sides hold
  tau_e(t_k). Split couplings are what two lockstep processes (actuator node, environment node)
  exchanging (position, velocity) once per period can reproduce exactly.

Classical RK4 is hand-written (a dozen lines) because the step must be jitted and called one
step at a time; scipy's RK45 is adaptive and is used only as an independent check (benchmark).
"""

from __future__ import annotations

from numba import njit

from mrfob_sim.core.actuator import actuator_derivative
from mrfob_sim.core.environment import environment_derivative

__all__ = [
    'COUPLINGS',
    'COUPLING_MONOLITHIC',
    'COUPLING_SPLIT_EXTRAPOLATE',
    'COUPLING_SPLIT_HOLD',
    'COUPLING_SPLIT_TORQUE',
    'DEFAULT_DT',
    'advance_actuator',
    'advance_environment',
    'coupling_code',
    'integrate_period',
    'n_substeps',
    'rk4_actuator',
    'rk4_coupled',
    'rk4_environment',
    'split_coefficients',
]

DEFAULT_DT = 1.0e-4  # RK4 step [s] (paper Section IV)

X_THETA, X_THETA_DOT, X_Q, X_Q_DOT, X_Z, X_E_FRC = 0, 1, 2, 3, 4, 5
N_STATE = 6

COUPLING_MONOLITHIC = 0
COUPLING_SPLIT_HOLD = 1
COUPLING_SPLIT_EXTRAPOLATE = 2
COUPLING_SPLIT_TORQUE = 3
COUPLINGS = {
    'monolithic': COUPLING_MONOLITHIC,
    'split_hold': COUPLING_SPLIT_HOLD,
    'split_extrapolate': COUPLING_SPLIT_EXTRAPOLATE,
    'split_torque': COUPLING_SPLIT_TORQUE,
}


def coupling_code(name: str) -> int:
    """Return the kernel code of a coupling name (one of COUPLINGS), else raise ValueError."""
    if name not in COUPLINGS:
        msg = f'coupling {name!r} is not one of {", ".join(COUPLINGS)}'
        raise ValueError(msg)
    return COUPLINGS[name]


def n_substeps(period: float, h: float = DEFAULT_DT) -> int:
    """Return the integer number of RK4 steps h [s] per controller period [s], else raise."""
    if not (period > 0.0 and h > 0.0):
        msg = f'period = {period} s and h = {h} s must be > 0'
        raise ValueError(msg)
    n = round(period / h)
    if n < 1 or abs(n * h - period) > 1e-9 * period:
        msg = f'controller period {period} s is not an integer multiple of the RK4 step {h} s'
        raise ValueError(msg)
    return int(n)


@njit(cache=True)
def _coupled_rates(th, thd, q, qd, z, tau_m, J_m, k, fr_code, fr_p, J_e, d_e, k_e):
    tau_e = k * (th - q)
    thdd, zd, _, pw = actuator_derivative(thd, z, tau_m, tau_e, J_m, fr_code, fr_p)
    qdd = environment_derivative(q, qd, tau_e, J_e, d_e, k_e)
    return thd, thdd, qd, qdd, zd, pw


@njit(cache=True)
def rk4_coupled(x, tau_m, act_p, fr_code, fr_p, J_e, d_e, k_e, h):
    """Advance the coupled state x (in place) by one RK4 step h [s] with tau_m [N m] held."""
    J_m = act_p[0]
    k = act_p[1]
    th, thd, q, qd, z, E = x[X_THETA], x[X_THETA_DOT], x[X_Q], x[X_Q_DOT], x[X_Z], x[X_E_FRC]
    a1, b1, c1, d1, e1, f1 = _coupled_rates(th, thd, q, qd, z, tau_m, J_m, k, fr_code, fr_p,
                                            J_e, d_e, k_e)
    hh = 0.5 * h
    a2, b2, c2, d2, e2, f2 = _coupled_rates(th + hh * a1, thd + hh * b1, q + hh * c1,
                                            qd + hh * d1, z + hh * e1, tau_m, J_m, k, fr_code,
                                            fr_p, J_e, d_e, k_e)
    a3, b3, c3, d3, e3, f3 = _coupled_rates(th + hh * a2, thd + hh * b2, q + hh * c2,
                                            qd + hh * d2, z + hh * e2, tau_m, J_m, k, fr_code,
                                            fr_p, J_e, d_e, k_e)
    a4, b4, c4, d4, e4, f4 = _coupled_rates(th + h * a3, thd + h * b3, q + h * c3,
                                            qd + h * d3, z + h * e3, tau_m, J_m, k, fr_code,
                                            fr_p, J_e, d_e, k_e)
    s = h / 6.0
    x[X_THETA] = th + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    x[X_THETA_DOT] = thd + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    x[X_Q] = q + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    x[X_Q_DOT] = qd + s * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
    x[X_Z] = z + s * (e1 + 2.0 * e2 + 2.0 * e3 + e4)
    x[X_E_FRC] = E + s * (f1 + 2.0 * f2 + 2.0 * f3 + f4)


@njit(cache=True)
def _actuator_rates(th, thd, z, t, tau_m, c0, c1, c2, J_m, fr_code, fr_p):
    tau_e = c0 + c1 * th + c2 * t
    thdd, zd, _, pw = actuator_derivative(thd, z, tau_m, tau_e, J_m, fr_code, fr_p)
    return thd, thdd, zd, pw


@njit(cache=True)
def rk4_actuator(x, tau_m, c0, c1, c2, t_rel, act_p, fr_code, fr_p, h):
    """Advance the actuator part of x (theta, theta_dot, z, E_frc) by one RK4 step h [s].

    The spring torque is tau_e = c0 + c1 theta + c2 (t - t_k) [N m], t_rel = t - t_k [s] at the
    start of the step; q entries of x are not touched.
    """
    J_m = act_p[0]
    th, thd, z, E = x[X_THETA], x[X_THETA_DOT], x[X_Z], x[X_E_FRC]
    hh = 0.5 * h
    a1, b1, e1, f1 = _actuator_rates(th, thd, z, t_rel, tau_m, c0, c1, c2, J_m, fr_code, fr_p)
    a2, b2, e2, f2 = _actuator_rates(th + hh * a1, thd + hh * b1, z + hh * e1, t_rel + hh, tau_m,
                                     c0, c1, c2, J_m, fr_code, fr_p)
    a3, b3, e3, f3 = _actuator_rates(th + hh * a2, thd + hh * b2, z + hh * e2, t_rel + hh, tau_m,
                                     c0, c1, c2, J_m, fr_code, fr_p)
    a4, b4, e4, f4 = _actuator_rates(th + h * a3, thd + h * b3, z + h * e3, t_rel + h, tau_m,
                                     c0, c1, c2, J_m, fr_code, fr_p)
    s = h / 6.0
    x[X_THETA] = th + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    x[X_THETA_DOT] = thd + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    x[X_Z] = z + s * (e1 + 2.0 * e2 + 2.0 * e3 + e4)
    x[X_E_FRC] = E + s * (f1 + 2.0 * f2 + 2.0 * f3 + f4)


@njit(cache=True)
def _environment_rates(q, qd, t, d0, d1, d2, J_e, d_e, k_e):
    return qd, environment_derivative(q, qd, d0 + d1 * q + d2 * t, J_e, d_e, k_e)


@njit(cache=True)
def rk4_environment(x, d0, d1, d2, t_rel, J_e, d_e, k_e, h):
    """Advance the environment part of x (q, q_dot) by one RK4 step h [s].

    The spring torque is tau_e = d0 + d1 q + d2 (t - t_k) [N m]; theta entries are not touched.
    """
    q, qd = x[X_Q], x[X_Q_DOT]
    hh = 0.5 * h
    c1, e1 = _environment_rates(q, qd, t_rel, d0, d1, d2, J_e, d_e, k_e)
    c2, e2 = _environment_rates(q + hh * c1, qd + hh * e1, t_rel + hh, d0, d1, d2, J_e, d_e, k_e)
    c3, e3 = _environment_rates(q + hh * c2, qd + hh * e2, t_rel + hh, d0, d1, d2, J_e, d_e, k_e)
    c4, e4 = _environment_rates(q + h * c3, qd + h * e3, t_rel + h, d0, d1, d2, J_e, d_e, k_e)
    s = h / 6.0
    x[X_Q] = q + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    x[X_Q_DOT] = qd + s * (e1 + 2.0 * e2 + 2.0 * e3 + e4)


@njit(cache=True)
def split_coefficients(coupling, k, theta, theta_dot, q, q_dot):
    """Return (c0, c1, c2, d0, d1, d2) of the split coupling from the t_k values.

    Actuator side tau_e = c0 + c1 theta + c2 (t - t_k); environment side
    tau_e = d0 + d1 q + d2 (t - t_k). ``coupling`` is a split ``COUPLING_*`` code.
    """
    if coupling == COUPLING_SPLIT_TORQUE:
        tau_e = k * (theta - q)
        return tau_e, 0.0, 0.0, tau_e, 0.0, 0.0
    if coupling == COUPLING_SPLIT_EXTRAPOLATE:
        return -k * q, k, -k * q_dot, k * theta, -k, k * theta_dot
    return -k * q, k, 0.0, k * theta, -k, 0.0


@njit(cache=True)
def advance_actuator(x, tau_m, c0, c1, c2, act_p, fr_code, fr_p, h, n):
    """Advance the actuator part of x by n RK4 steps h [s] from t_k (spring as in rk4_actuator)."""
    for j in range(n):
        rk4_actuator(x, tau_m, c0, c1, c2, j * h, act_p, fr_code, fr_p, h)


@njit(cache=True)
def advance_environment(x, d0, d1, d2, J_e, d_e, k_e, h, n):
    """Advance the environment part of x by n RK4 steps h [s] from t_k (as rk4_environment)."""
    for j in range(n):
        rk4_environment(x, d0, d1, d2, j * h, J_e, d_e, k_e, h)


@njit(cache=True)
def integrate_period(x, tau_m, act_p, fr_code, fr_p, J_e, d_e, k_e, h, n_sub, coupling):
    """Advance x (in place) over one controller period of n_sub RK4 steps h [s], tau_m held."""
    if coupling == COUPLING_MONOLITHIC:
        for _ in range(n_sub):
            rk4_coupled(x, tau_m, act_p, fr_code, fr_p, J_e, d_e, k_e, h)
        return
    c0, c1, c2, d0, d1, d2 = split_coefficients(coupling, act_p[1], x[X_THETA],
                                                x[X_THETA_DOT], x[X_Q], x[X_Q_DOT])
    advance_actuator(x, tau_m, c0, c1, c2, act_p, fr_code, fr_p, h, n_sub)
    advance_environment(x, d0, d1, d2, J_e, d_e, k_e, h, n_sub)
