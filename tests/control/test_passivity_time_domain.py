"""Frequency-domain verdicts against time-domain energy of the linear ports (scipy lsim).

The time-domain models are written here from eqs. (1)-(2) in a different realisation from the
module's (the observer state is tau_frc_hat itself, (s + w_q) tau_frc_hat = w_q [(tau_m - tau_e)
- (J_r s + f_r) theta_dot]), and simulated with scipy.signal.lsim, independent of the
frequency-domain code. The supplied energy is E(t) = int_0^t u y dt from rest.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from mrfob_control.core.passivity import (
    Case,
    ControlOpen,
    EnvironmentLocked,
    FrictionFree,
    PDClosed,
    SystemParams,
    check_port,
    port_model,
)

J_M, K, WQ = 0.14, 58.0, 2 * math.pi * 100
PD = PDClosed()


def linear_port(port: str, J_r: float, *, env: str = 'locked', pd: bool = False, f_r=0.0):
    """Return (A, B, C, D) of the port from eqs. (1)-(2); states theta_dot, delta, hat, w_d."""

    def rhs(x, inp):
        theta_dot, delta, hat, w_d = x
        tau_e = K * delta
        u = -PD.P * tau_e - PD.D * PD.omega_d * (tau_e - w_d) if pd else 0.0
        q_dot = inp if port == 'environment' else 0.0
        tau_frc = -inp if port == 'friction' else 0.0
        tau_m = u + hat
        theta_ddot = (tau_m - tau_e - tau_frc) / J_M
        d_delta = theta_dot - q_dot if (port == 'environment' or env == 'locked') else 0.0
        d_hat = WQ * (-hat + (tau_m - tau_e) - J_r * theta_ddot - f_r * theta_dot)
        d_wd = PD.omega_d * (tau_e - w_d) if pd else 0.0
        y = -tau_e if port == 'environment' else theta_dot
        return np.array([theta_ddot, d_delta, d_hat, d_wd]), y

    n = 4
    A = np.column_stack([rhs(np.eye(n)[i], 0.0)[0] for i in range(n)])
    B = rhs(np.zeros(n), 1.0)[0][:, None]
    C = np.array([[rhs(np.eye(n)[i], 0.0)[1] for i in range(n)]])
    D = np.array([[rhs(np.zeros(n), 1.0)[1]]])
    return A, B, C, D


def energy(sys, t, u):
    """Supplied energy int_0^t u y dt from rest (trapezoid on the lsim grid)."""
    _, y, _ = scipy.signal.lsim(sys, u, t)
    return scipy.integrate.cumulative_trapezoid(u * y, t, initial=0.0)


def test_non_passive_port_generates_energy_at_w_min():
    """Friction port, environment locked: driven at w_min, E(t) goes negative and dE/dt ~ min/2."""
    J_r = 1.1 * J_M
    for pd in (False, True):
        case = Case('friction', environment=EnvironmentLocked(),
                    control=PD if pd else ControlOpen())
        v = check_port(port_model(SystemParams(J_M, K, J_r, 0.0, WQ), case))
        assert v.stable and not v.passive and v.min_re < 0.0
        sys = linear_port('friction', J_r, pd=pd)
        t_end = 400.0 if not pd else 100.0
        t = np.linspace(0.0, t_end, int(t_end * 125) + 1)  # ~40 samples per period
        u = np.sin(v.w_min * t)
        E = energy(sys, t, u)
        assert E[-1] < 0.0
        # Mean power over the second half equals Re[Y(j w_min)] / 2 to 5 %.
        half = t > t_end / 2
        slope = np.polyfit(t[half], E[half], 1)[0]
        assert slope == pytest.approx(0.5 * v.min_re, rel=0.05)


@pytest.mark.parametrize('pd', [False, True], ids=['control open', 'PD closed'])
def test_passive_environment_port_never_supplies_energy(pd):
    """Environment port at J_r = 1.1 J_m: E(t) >= 0 for sines, a chirp and steps of q_dot."""
    J_r = 1.1 * J_M
    case = Case('environment', control=PD if pd else ControlOpen(), friction=FrictionFree())
    v = check_port(port_model(SystemParams(J_M, K, J_r, 0.0, WQ), case))
    assert v.passive
    sys = linear_port('environment', J_r, pd=pd)
    t = np.linspace(0.0, 10.0, 50001)
    inputs = {f'sine {w:g} rad/s': np.sin(w * t) for w in (2.0, math.sqrt(K / J_M), 200.0)}
    inputs['chirp 0.1-100 Hz'] = scipy.signal.chirp(t, 0.1, t[-1], 100.0)
    inputs['step'] = np.where(t >= 0.5, 1.0, 0.0)
    inputs['steps'] = np.where(t >= 0.5, 1.0, 0.0) - 2.0 * np.where(t >= 7.3, 1.0, 0.0)
    for name, u in inputs.items():
        E = energy(sys, t, u)
        assert E.min() >= -1e-6 * np.abs(E).max(), name


def test_unstable_verdict_matches_free_response_growth():
    """J_r = 0.9 J_m: the free response grows at the rate Re(p) of the reported unstable pole."""
    J_r = 0.9 * J_M
    v = check_port(port_model(SystemParams(J_M, K, J_r, 0.0, WQ),
                              Case('environment', control=ControlOpen(), friction=FrictionFree())))
    assert not v.passive and not v.stable and 'unstable: pole' in v.reason
    rate = max(p.real for p in v.poles)
    assert rate > 0.0
    t = np.linspace(0.0, 200.0, 40001)
    _, y, _ = scipy.signal.lsim(linear_port('environment', J_r), np.zeros_like(t), t,
                                X0=[1e-3, 0.0, 0.0, 0.0])
    early = np.abs(y[(t > 50.0) & (t < 100.0)]).max()
    late = np.abs(y[(t > 150.0) & (t < 200.0)]).max()
    assert math.log(late / early) / 100.0 == pytest.approx(rate, rel=0.02)
