"""The force loop of eqs. (1)-(2) with a linear environment, linearised, from tau_ref to tau_e.

Continuous time, with the plant's viscous friction f_m theta' only (Coulomb friction, stiction
and the Stribeck term are what the compensations are for; they have no linearisation at
theta' = 0):

    J_m theta'' = tau_m - tau_e - f_m theta',     tau_e = k (theta - q)
    J_e q''     = tau_e - d_e q' - k_e q
    u           = (1 + P) tau_ref - P tau_e + D F(s) x,   F(s) = omega_d s / (s + omega_d)

with x = tau_ref - tau_e (derivative on the error) or x = -tau_e (on the measurement), and

    none:   tau_m = u
    model:  tau_m = u + f_m theta'         (the viscous part of eq. (21))
    mrfob:  tau_m = u + z - J_r omega_q theta',   z' = omega_q (u - tau_e - f_r theta')
    dob:    tau_m = u + z - J_n omega_q theta',   z' = omega_q u

(the MR-FOB of :mod:`mrfob_control.core.observer` with tau_m eliminated from z'). Where the
derivative acts changes the zeros of tau_e / tau_ref, never the poles: the damping of the
loop is the same for both forms. The controller's sampling at 2 kHz is left out (the
dominant poles lie below 60 rad/s, the sampling's phase lag there is under 1 degree);
``tests/tools/test_linear_loop.py`` compares this model with the offline runner on a plant
with viscous friction only.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from mrfob_control.core.compensation import ControllerParams

__all__ = ['LoopPoles', 'closed_loop', 'dominant_poles', 'overshoot_pct',
           'second_order_zeta']


def closed_loop(J_m: float, k: float, f_m: float, J_e: float, d_e: float, k_e: float,
                c: ControllerParams):
    """Return the linear closed loop tau_ref -> tau_e as a python-control StateSpace.

    J_m [kg m^2], k [N m/rad], f_m [N m s/rad] of the plant; J_e [kg m^2], d_e [N m s/rad],
    k_e [N m/rad] of the environment; ``c`` the controller (compensation, J_r, f_r, omega_q,
    P, D, omega_d, derivative_on; the model-based compensation uses ``c.model.f_m``).
    """
    import control

    pd = c.pd
    on_error = pd.derivative_on == 'error'
    # States: theta, theta', q, q', w (derivative filter), z (observer).
    TH, TD, Q, QD, W, Z = range(6)
    n = 6
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    tau_e = np.zeros(n)
    tau_e[TH], tau_e[Q] = k, -k
    # u = c_u x + d_u tau_ref; D F(s) x realised as D omega_d (x - w), w' = omega_d (x - w).
    x_of = -tau_e
    d_x = 1.0 if on_error else 0.0
    wd = pd.omega_d if math.isfinite(pd.omega_d) else 1e9
    c_u = -pd.P * tau_e + pd.D * wd * x_of
    c_u[W] -= pd.D * wd
    d_u = 1.0 + pd.P + pd.D * wd * d_x
    A[W] = wd * x_of
    A[W, W] -= wd
    B[W, 0] = wd * d_x
    # tau_m = c_m x + d_m tau_ref
    c_m, d_m = c_u.copy(), d_u
    if c.compensation == 'model':
        c_m[TD] += c.model.f_m
    elif c.compensation in ('mrfob', 'dob'):
        c_m[Z] += 1.0
        c_m[TD] -= c.J_r * c.omega_q
        A[Z] = c.omega_q * c_u
        B[Z, 0] = c.omega_q * d_u
        if c.compensation == 'mrfob':
            A[Z] -= c.omega_q * tau_e
            A[Z, TD] -= c.omega_q * c.f_r
    A[TH, TD] = 1.0
    A[TD] = (c_m - tau_e) / J_m
    A[TD, TD] -= f_m / J_m
    B[TD, 0] = d_m / J_m
    A[Q, QD] = 1.0
    A[QD] = tau_e / J_e
    A[QD, Q] -= k_e / J_e
    A[QD, QD] -= d_e / J_e
    keep = n if c.compensation in ('mrfob', 'dob') else Z  # z is the last state
    return control.ss(A[:keep, :keep], B[:keep], tau_e[:keep].reshape(1, -1), [[0.0]])


@dataclass(frozen=True)
class LoopPoles:
    """The mode that carries most of a loop's step response, and all the poles."""

    zeta: float  # damping ratio of that mode's pole pair (1.0 for a real pole)
    omega_n: float  # its natural frequency |lambda| [rad/s]
    weight: float  # its amplitude in the unit-step response (both poles of a pair)
    poles: np.ndarray  # all closed-loop poles [rad/s]


def dominant_poles(sys) -> LoopPoles:
    """Return the mode (real pole or complex pair) of ``sys`` weighing most in its step response.

    The weight of pole lambda_i is |g_i| = |C v_i w_i B / lambda_i| (v_i, w_i its right and
    left eigenvectors): the amplitude of its mode in the unit-step response, counted twice for a
    complex pair. The least damped pair is not always the one that rings in tau_e: with the
    soft environment it is the motor against J_e = 0.001 kg m^2 at 270 rad/s, which tau_e
    barely shows.
    """
    lam, g = _modes(sys)
    weight = np.abs(g)
    tol = 1e-9 * np.maximum(1.0, np.abs(lam))
    modes = np.flatnonzero(lam.imag > -tol)  # one pole of each pair, and the real poles
    weight = np.where(lam.imag > tol, 2.0 * weight, weight)
    i = modes[int(np.argmax(weight[modes]))]
    zeta = 1.0 if lam[i].imag <= tol[i] else float(-lam[i].real / abs(lam[i]))
    return LoopPoles(zeta, float(abs(lam[i])), float(weight[i]), lam)


def _modes(sys):
    """Return the poles lambda_i of ``sys`` and the step-response weights C v_i w_i B / lambda_i.

    The unit-step response is y(t) = sum_i g_i (exp(lambda_i t) - 1) (distinct poles).
    """
    lam, V = np.linalg.eig(np.asarray(sys.A))
    W = np.linalg.inv(V)
    g = (np.asarray(sys.C) @ V).ravel() * (W @ np.asarray(sys.B)).ravel() / lam
    return lam, g


def overshoot_pct(sys, n: int = 20001) -> float:
    """Return the overshoot [%] of the unit-step response of stable ``sys`` (beyond its DC gain).

    Evaluated from the modes on n points over 10 time constants of the slowest pole: a
    millisecond per loop, where python-control's step_info (the test's oracle) takes 0.1 s,
    and the scans for a damping that makes a claim hold take hundreds.
    """
    lam, g = _modes(sys)
    if np.any(lam.real >= 0.0):
        msg = f'the loop is unstable (poles {np.round(lam, 3)}): no overshoot'
        raise ValueError(msg)
    t = np.linspace(0.0, 10.0 / float(np.min(-lam.real)), n)
    y = np.real(g @ np.expm1(np.outer(lam, t)))
    final = float(np.real(-np.sum(g)))
    return max(0.0, 100.0 * (float(np.max(y)) - final) / abs(final))


def second_order_zeta(overshoot: float) -> float:
    """Return the damping ratio of a pole pair without zeros that overshoots ``overshoot`` %."""
    ln = math.log(overshoot / 100.0)
    return -ln / math.sqrt(math.pi ** 2 + ln * ln)
