"""State-space assembly of eqs. (1) and (2) with the terminations of a case closed.

Continuous time: the plant, the MR-FOB and the PD (when closed) as one linear system from the
port input to the port output. Sampled data: the exact ZOH discretisation of the plant, the
contract's discrete MR-FOB and PD, and the bilinear map that the exact test works on (the
pairing of port variables with samples is derived in :mod:`mrfob_control.core.passivity`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import functools
import math

import numpy as np
import scipy.linalg

from mrfob_control.core.validation import require_positive

from .terminations import (
    Case,
    EnvironmentImpedance,
    FrictionViscous,
    PDClosed,
    Sampling,
    SpringEndFree,
    SystemParams,
)

__all__ = ['observer_discrete_ss']


class _Signals:
    """Linear signals as row vectors over [x; w] (hand-rolled: a 4-7 state model, no overhead)."""

    def __init__(self, names: Sequence[str], n_in: int) -> None:
        self.index = {n: i for i, n in enumerate(names)}
        self.n = len(names)
        self.width = self.n + n_in

    def zero(self) -> np.ndarray:
        return np.zeros(self.width)

    def state(self, name: str) -> np.ndarray:
        v = self.zero()
        v[self.index[name]] = 1.0
        return v

    def inp(self, i: int = 0) -> np.ndarray:
        v = self.zero()
        v[self.n + i] = 1.0
        return v


@dataclass(frozen=True)
class _Plant:
    """Continuous plant with its physical terminations closed: x_dot = A x + B [tau_m, w]."""

    A: np.ndarray
    B: np.ndarray  # columns: tau_m (applied motor torque), w (physical port input or zeros)
    c_tau_e: np.ndarray  # tau_e = c_tau_e x
    c_theta_dot: np.ndarray  # theta_dot = c_theta_dot x
    c_port: np.ndarray  # physical port output y = c_port x + d_port w (zeros for control port)
    d_port: float
    names: tuple[str, ...]


def _plant(params: SystemParams, case: Case) -> _Plant:
    """Eq. (1) with the environment and friction terminations of ``case`` closed."""
    env, fr = case.environment, case.friction
    names = ['theta_dot']
    if not isinstance(env, SpringEndFree):
        names.append('delta')  # spring deflection theta - q [rad]
    if isinstance(env, EnvironmentImpedance):
        names += ['q', 'q_dot']
    sg = _Signals(names, 2)  # inputs: tau_m, w
    tau_m, w = sg.inp(0), sg.inp(1)
    theta_dot = sg.state('theta_dot')
    tau_e = params.k * sg.state('delta') if 'delta' in sg.index else sg.zero()
    if case.port == 'friction':
        tau_frc = -w  # port input is -tau_frc
    elif isinstance(fr, FrictionViscous):
        tau_frc = fr.f_m * theta_dot
    else:
        tau_frc = sg.zero()
    rows = {'theta_dot': (tau_m - tau_e - tau_frc) / params.J_m}
    if 'delta' in sg.index:
        if case.port == 'environment':
            q_dot = w
        elif isinstance(env, EnvironmentImpedance):
            q_dot = sg.state('q_dot')
        else:  # locked
            q_dot = sg.zero()
        rows['delta'] = theta_dot - q_dot
    if isinstance(env, EnvironmentImpedance):
        q = sg.state('q')
        rows['q'] = sg.state('q_dot')
        rows['q_dot'] = (tau_e - env.d_e * sg.state('q_dot') - env.k_e * q) / env.J_e
    M = np.array([rows[n] for n in names])
    if case.port == 'environment':
        port = -tau_e
    elif case.port == 'friction':
        port = theta_dot
    else:
        port = sg.zero()
    n = sg.n
    return _Plant(M[:, :n], M[:, n:], tau_e[:n], theta_dot[:n], port[:n], float(port[n + 1]),
                  tuple(names))


def _continuous_ss(params: SystemParams, case: Case):
    """Return the closed continuous interconnection (A, B, C, D) from port input to output."""
    pl = _plant(params, case)
    n_p = pl.A.shape[0]
    names = [*pl.names, 'z']
    pd = case.control if isinstance(case.control, PDClosed) else None
    if pd is not None:
        names.append('w_d')  # derivative filter state: w_d_dot = omega_d (e - w_d)
    sg = _Signals(names, 1)
    xp = np.zeros((n_p, sg.width))
    xp[:, :n_p] = np.eye(n_p)
    tau_e, theta_dot = pl.c_tau_e @ xp, pl.c_theta_dot @ xp
    z, w_in = sg.state('z'), sg.inp(0)
    if case.port == 'control':
        u = w_in  # input u; nu = u / s is handled below
    elif pd is not None:
        e = -tau_e
        u = pd.P * e + pd.D * pd.omega_d * (e - sg.state('w_d'))
    else:
        u = sg.zero()
    tau_m = u + z - params.J_r * params.omega_q * theta_dot
    w_phys = w_in if case.port != 'control' else sg.zero()
    rows = list((pl.A @ xp) + np.outer(pl.B[:, 0], tau_m) + np.outer(pl.B[:, 1], w_phys))
    rows.append(params.omega_q * (-z + (tau_m - tau_e)
                                  + (params.J_r * params.omega_q - params.f_r) * theta_dot))
    if pd is not None:
        rows.append(pd.omega_d * (-tau_e - sg.state('w_d')))
    M = np.array(rows)
    n = sg.n
    A, B = M[:, :n], M[:, n:]
    if case.port == 'control':
        # Z_nu(s) = s C (sI - A)^-1 B = C A (sI - A)^-1 B + C B (C B = 0: tau_e has no
        # feedthrough from u), the exact realisation of nu -> tau_e with u = s nu.
        C = tau_e[:n][None, :]
        return A, B, C @ A, C @ B, tuple(names)
    y = pl.c_port @ xp + pl.d_port * w_in
    return A, B, y[None, :n], np.array([[y[n]]]), tuple(names)


# Cached: the plant does not depend on J_r, f_r, omega_q, so margins and maps reuse it.
@functools.lru_cache(maxsize=512)
def _zoh_cached(A_bytes: bytes, n: int, B_bytes: bytes, c_port_bytes: bytes, T: float):
    A = np.frombuffer(A_bytes).reshape(n, n)
    B = np.frombuffer(B_bytes).reshape(n, -1)
    c = np.frombuffer(c_port_bytes)
    # Van Loan: expm([[A, I, 0], [0, 0, I], [0, 0, 0]] T) holds Phi = e^{AT},
    # Psi = int_0^T e^{As} ds and Lam = int_0^T int_0^s e^{Ar} dr ds.
    big = np.zeros((3 * n, 3 * n))
    big[:n, :n] = A
    big[:n, n:2 * n] = np.eye(n)
    big[n:2 * n, 2 * n:] = np.eye(n)
    E = scipy.linalg.expm(big * T)
    Psi, Lam = E[:n, n:2 * n], E[:n, 2 * n:]
    dPhi = A @ Psi  # Phi - I, without the cancellation of forming e^{AT} - I
    Gam = Psi @ B
    c_bar = c @ Psi / T  # average of the port output over the interval
    d_bar = c @ Lam @ B / T
    out = (dPhi, Gam, c_bar, d_bar)
    for arr in out:
        arr.setflags(write=False)  # cached: shared between calls
    return out


def _zoh(pl: _Plant, T: float):
    """Exact ZOH discretisation of the plant and of the interval average of its port output."""
    A = np.ascontiguousarray(pl.A, dtype=float)
    B = np.ascontiguousarray(pl.B, dtype=float)
    c = np.ascontiguousarray(pl.c_port, dtype=float)
    return _zoh_cached(A.tobytes(), A.shape[0], B.tobytes(), c.tobytes(), float(T))


def _observer_step(params: SystemParams, T: float, z, u, tau_e, theta_dot):
    """Contract's discrete MR-FOB on linear signals: return (tau_m[k], z[k+1] - z[k]).

    tau_m[k] = u[k] + z[k] - J_r omega_q theta_dot[k] (no clamp in the linear analysis) and
    z[k+1] = a z[k] + (1 - a) [(tau_m[k] - tau_e[k]) + (J_r omega_q - f_r) theta_dot[k]],
    a = exp(-omega_q T); 1 - a is formed with expm1 to keep its digits for small omega_q T.
    """
    tau_m = u + z - params.J_r * params.omega_q * theta_dot
    one_minus_a = -math.expm1(-params.omega_q * T)
    dz = one_minus_a * (-z + (tau_m - tau_e)
                        + (params.J_r * params.omega_q - params.f_r) * theta_dot)
    return tau_m, dz


def observer_discrete_ss(params: SystemParams, T: float):
    """Return (Phi, B, C, D) of the discrete MR-FOB: state z, inputs [u, tau_e, theta_dot].

    Output tau_m [N m]. The same rows build the sampled-data loop, so a test that runs this
    model against the core's step function checks the loop the analysis uses.
    """
    sg = _Signals(['z'], 3)
    tau_m, dz = _observer_step(params, require_positive('T', T), sg.state('z'), sg.inp(0),
                               sg.inp(1), sg.inp(2))
    return (np.array([[1.0 + dz[0]]]), dz[None, 1:], tau_m[None, :1], tau_m[None, 1:])


def _discrete_ss(params: SystemParams, case: Case, sampling: Sampling):
    """Return the closed sampled-data loop (Delta, B, C, D), Phi = I + Delta, from port input."""
    T = sampling.period
    pl = _plant(params, case)
    n_p = pl.A.shape[0]
    dPhi, Gam, c_bar, d_bar = _zoh(pl, T)
    pd = case.control if isinstance(case.control, PDClosed) else None
    names = [*pl.names, 'z']
    if pd is not None:
        names += ['d_prev', 'e_prev']  # filtered derivative d[k-1] and e[k-1] (core PD)
    if sampling.delay:
        names.append('tau_m_prev')  # torque computed at the previous tick, applied now
    if case.port == 'control':
        names.append('nu_prev')
    sg = _Signals(names, 1)
    xp = np.zeros((n_p, sg.width))
    xp[:, :n_p] = np.eye(n_p)
    tau_e, theta_dot = pl.c_tau_e @ xp, pl.c_theta_dot @ xp
    z, w_in = sg.state('z'), sg.inp(0)
    e = -tau_e
    if case.port == 'control':
        u = (w_in - sg.state('nu_prev')) / T
    elif pd is not None:
        a_d = math.exp(-pd.omega_d * T)
        one_minus_ad = -math.expm1(-pd.omega_d * T)
        d = a_d * sg.state('d_prev') + one_minus_ad * (e - sg.state('e_prev')) / T
        u = pd.P * e + pd.D * d
    else:
        u = sg.zero()
    tau_c, dz = _observer_step(params, T, z, u, tau_e, theta_dot)  # computed tau_m[k]
    tau_app = sg.state('tau_m_prev') if sampling.delay else tau_c
    w_phys = w_in if case.port != 'control' else sg.zero()
    # Rows of Delta = Phi_cl - I (next state minus current state), formed without cancellation.
    rows = list(dPhi @ xp + np.outer(Gam[:, 0], tau_app) + np.outer(Gam[:, 1], w_phys))
    rows.append(dz)
    if pd is not None:
        rows.append(d - sg.state('d_prev'))
        rows.append(e - sg.state('e_prev'))
    if sampling.delay:
        rows.append(tau_c - sg.state('tau_m_prev'))
    if case.port == 'control':
        rows.append(w_in - sg.state('nu_prev'))
    M = np.array(rows)
    n = sg.n
    if case.port == 'control':
        y = tau_e  # sampled tau_e[k]
    else:
        y = c_bar @ xp + d_bar[0] * tau_app + d_bar[1] * w_phys
    return M[:, :n], M[:, n:], y[None, :n], np.array([[y[n]]]), tuple(names)


def _bilinear_to_continuous(dPhi, B, C, D, T):
    """Map a discrete system (Phi = I + dPhi) by s = (2/T)(z-1)/(z+1) to continuous form.

    Z_d(e^{j w T}) = Z_c(j Omega), Omega = (2/T) tan(w T / 2); stability and positive realness
    are preserved. A_c = alpha dPhi (2I + dPhi)^-1, B_c = B, C_c = 2 alpha C (2I + dPhi)^-2,
    D_c = D - C (2I + dPhi)^-1 B with alpha = 2/T.
    """
    n = dPhi.shape[0]
    alpha = 2.0 / T
    S = 2.0 * np.eye(n) + dPhi  # I + Phi
    Sinv = np.linalg.inv(S)
    A_c = alpha * dPhi @ Sinv
    C_c = 2.0 * alpha * C @ Sinv @ Sinv
    D_c = D - C @ Sinv @ B
    return A_c, B, C_c, D_c
