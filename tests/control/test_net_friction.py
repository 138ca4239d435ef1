"""The net friction map theta' -> tau_frc - tau_frc_hat (core/passivity/net_friction.py).

Three independent routes meet: the symbolic solution of eqs. (1)-(2), the port verdicts of
the system S with viscous friction (Lemma 4), and the energy balance of the Fig. 4 runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_control.core.passivity import (
    Case,
    ControlOpen,
    EnvironmentLocked,
    FrictionViscous,
    SystemParams,
    check_net_friction,
    is_passive,
    net_friction_tf,
)
from mrfob_tools.offline.scenario import load_scenario, run_scenario

J_M, K, OMEGA_Q = 0.14, 58.0, 2 * math.pi * 100.0


def test_tau_net_follows_from_eqs_1_and_2():
    """Passes if tau_frc - tau_frc_hat = (1 - Q) tau_frc + H theta' solves eqs. (1)-(2)."""
    import sympy as sp  # here, not at collection: every pytest-xdist worker imports the module
    s = sp.Symbol('s')
    J_m, J_r, w_q = sp.symbols('J_m J_r omega_q', positive=True)
    f_r = sp.Symbol('f_r', nonnegative=True)
    th, tm, te, tf, that = sp.symbols('th tm te tf that')
    Q = w_q / (s + w_q)
    sol = sp.solve([sp.Eq(J_m * s * th, tm - te - tf),  # eq. (1), th = theta_dot
                    sp.Eq(that, Q * ((tm - te) - (J_r * s + f_r) * th))],  # eq. (2)
                   [tm, that], dict=True)[0]
    H = Q * ((J_r - J_m) * s + f_r)
    assert sp.simplify(tf - sol[that] - ((1 - Q) * tf + H * th)) == 0
    num, den = net_friction_tf(0.14, 0.154, 0.05, 600.0)
    Hn = H.subs({J_m: 0.14, J_r: 0.154, f_r: 0.05, w_q: 600.0})
    for w in (0.1, 10.0, 1e3, 1e5):
        assert complex(Hn.subs(s, sp.I * w)) == pytest.approx(
            np.polyval(num, 1j * w) / np.polyval(den, 1j * w), rel=1e-12)


@pytest.mark.parametrize('ratio', np.linspace(0.5, 1.5, 11))
@pytest.mark.parametrize('f_r', [0.0, 0.05, 0.5])
@pytest.mark.parametrize('f_m', [0.0, 1.0, 20.0, 60.0])
def test_viscous_verdict_equals_lemma_4_on_both_ports(ratio, f_r, f_m):
    """Passes if the map's verdict equals the environment and control port verdicts of S."""
    p = SystemParams(J_M, K, ratio * J_M, f_r, OMEGA_Q)
    friction = FrictionViscous(f_m)
    env = is_passive(p, Case('environment', control=ControlOpen(), friction=friction))
    ctl = is_passive(p, Case('control', environment=EnvironmentLocked(), friction=friction))
    net = check_net_friction(J_M, ratio * J_M, f_r, OMEGA_Q, f_m).passive
    assert net == env == ctl
    assert net == (f_r >= 0 and f_m + OMEGA_Q * (ratio - 1.0) * J_M >= -1e-12)


def test_crossover_is_where_the_real_part_changes_sign():
    """Passes if Re G(j w_c) = 0, Re G < 0 above w_c and min_re is the infimum on a grid."""
    v = check_net_friction(J_M, 0.9 * J_M, 0.5, OMEGA_Q)
    assert not v.passive and v.crossover is not None
    num, den = net_friction_tf(J_M, 0.9 * J_M, 0.5, OMEGA_Q)
    re = lambda w: (np.polyval(num, 1j * w) / np.polyval(den, 1j * w)).real  # noqa: E731
    assert abs(re(v.crossover)) < 1e-9
    assert re(1.01 * v.crossover) < 0 < re(0.99 * v.crossover)
    grid = np.logspace(-2, 8, 4001)
    assert re(grid).min() == pytest.approx(v.min_re, rel=1e-3)
    assert 'NOT passive' in v.describe() and 'generates energy above' in v.describe()


@pytest.mark.parametrize(('scenario', 'sign'), [('fig4a', -1.0), ('fig4b', 1.0)])
def test_fig4_energy_splits_into_the_two_parts(scenario, sign):
    """Passes if eps_frc = E[(1 - Q) tau_frc] + E[H theta'] within the sampling error.

    E[x] = int theta' x dt over the run (continuous filters applied to the recorded theta'
    and tau_frc). The H part carries the sign the verdict predicts: it is what turns eps_frc
    negative for J_r = 0.9 J_m. The tolerance, 0.25 J on eps_frc of 0.5-0.9 J, is the
    implemented observer against the continuous model: it holds tau_m - tau_e of the last
    tick (up to 16 N m, changing by up to 0.15 N m per 0.1 ms tick at the end of the chirp),
    so tau_frc_hat lags the continuous one by up to 0.46 N m there.
    """
    import scipy.signal as sg  # here, not at collection (as sympy above)

    sc = load_scenario(scenario)
    (r,) = run_scenario(sc)
    c = sc.controllers[0].params
    J_m = sc.plant.actuator.J_m
    dt = r.t[1] - r.t[0]
    num, den = net_friction_tf(J_m, c.J_r, c.f_r, c.omega_q)
    _, y_h, _ = sg.lsim((num, den), r.theta_dot, r.t)
    _, y_q, _ = sg.lsim(([1.0, 0.0], [1.0, c.omega_q]), r.tau_frc, r.t)
    e_h = np.cumsum(r.theta_dot * y_h) * dt
    e_q = np.cumsum(r.theta_dot * y_q) * dt
    assert np.max(np.abs(e_h + e_q - r.eps_frc)) < 0.25
    assert check_net_friction(J_m, c.J_r, c.f_r, c.omega_q).passive == (sign > 0)
    assert sign * e_h.min() >= -1e-9 and sign * e_h[-1] > 0.3
    if sign < 0:
        assert e_h.min() < r.eps_frc.min() < 0
