"""Sampled-data passivity: the discrete loop of the observer contract, its limit T -> 0."""

from __future__ import annotations


import numpy as np
import pytest
import scipy.signal

from mrfob_control.core.observer import MRFOB, MRFOBParams
from mrfob_control.core.passivity import (
    Sampling,
    SystemParams,
    check_port,
    jr_margin,
    observer_discrete_ss,
    port_model,
)
from passivity_cases import CTRL_LOCKED, ENV_OPEN, FRIC_FREE, FRIC_LOCKED, J_M, K, WQ



def params(J_r=1.1 * J_M, f_r=0.0, omega_q=WQ):
    return SystemParams(J_M, K, J_r, f_r, omega_q)


@pytest.mark.parametrize('delay', [False, True])
def test_bilinear_form_equals_unit_circle_response(delay):
    """Z_d(e^{jwT}) from the discrete model equals the exact-test form at Omega = 2/T tan(wT/2)."""
    T = 5e-4
    for case in (ENV_OPEN, CTRL_LOCKED, FRIC_LOCKED):
        m = port_model(params(), case, Sampling(T, delay))
        ws = np.array([1.0, 20.0, 500.0, 3000.0, 6000.0])
        num, den = m.exact_tf
        Om = 2.0 / T * np.tan(ws * T / 2.0)
        np.testing.assert_allclose(m.frequency_response(ws),
                                   np.polyval(num, 1j * Om) / np.polyval(den, 1j * Om),
                                   rtol=1e-7)


def test_discrete_response_tends_to_continuous_linearly_in_T():
    """|Z_d(e^{jwT}) - Z(jw)| / |Z(jw)| falls about tenfold per decade of T (O(T)).

    w = 20 rad/s sits next to the lightly damped resonance sqrt(k/J_m) = 20.35 rad/s, where the
    constant of the O(T) error is largest (5e-3 at T = 1e-6 s).
    """
    ws = np.array([2.0, 20.0, 100.0])
    for case in (ENV_OPEN, CTRL_LOCKED, FRIC_LOCKED):
        zc = port_model(params(), case).frequency_response(ws)
        errs = []
        for T in (1e-4, 1e-5, 1e-6):
            zd = port_model(params(), case, Sampling(T)).frequency_response(ws)
            errs.append(np.max(np.abs(zd - zc) / np.abs(zc)))
        assert errs[-1] < 1e-2
        assert 5.0 < errs[0] / errs[1] < 20.0 and 5.0 < errs[1] / errs[2] < 20.0


def test_discrete_verdicts_tend_to_continuous():
    """At T = 1e-6 s the verdicts equal the continuous ones; min Re converges to within 1e-3."""
    for J_r, case in [(1.1 * J_M, ENV_OPEN), (0.9 * J_M, ENV_OPEN), (1.1 * J_M, FRIC_LOCKED),
                      (1.1 * J_M, FRIC_FREE), (0.5 * J_M, FRIC_FREE)]:
        vc = check_port(port_model(params(J_r), case))
        vd = check_port(port_model(params(J_r), case, Sampling(1e-6)))
        assert vd.passive == vc.passive, case.describe()
        if vc.stable:
            assert vd.min_re == pytest.approx(vc.min_re, rel=1e-3, abs=1e-9)


def test_jr_bounds_move_with_omega_q_T():
    """Lower bound -> J_m as T -> 0 and an upper bound J_r_max ~ 2 J_m / (omega_q T) appears."""
    lows = []
    for T in (1e-3, 1e-4, 1e-5):
        m = jr_margin(params(J_M), ENV_OPEN, Sampling(T))
        assert m.interval and m.J_r_max is not None
        assert m.J_r_max == pytest.approx(2.0 * J_M / (WQ * T), rel=3e-3)
        lows.append(abs(m.J_r_min - J_M) / J_M)
    assert lows[0] > lows[1] > lows[2] and lows[2] < 1e-4
    assert jr_margin(params(J_M), ENV_OPEN).J_r_max is None  # continuous: unbounded above


def test_control_port_sampled_deficit_vanishes_with_T():
    """Sampled control port: min Re[Z_d] < 0 but proportional to T, -> 0 as in continuous time."""
    mins = [check_port(port_model(params(), CTRL_LOCKED, Sampling(T))).min_re
            for T in (1e-4, 1e-5)]
    assert mins[0] < 0.0 and mins[1] < 0.0
    assert mins[0] / mins[1] == pytest.approx(10.0, rel=0.2)
    assert check_port(port_model(params(), CTRL_LOCKED)).passive


def test_two_khz_one_hundred_hz_case():
    """2 kHz, omega_q = 2 pi 100: environment port passive without delay, not with one sample."""
    v = check_port(port_model(params(), ENV_OPEN, Sampling(1 / 2000)))
    assert v.passive
    vd = check_port(port_model(params(), ENV_OPEN, Sampling(1 / 2000, delay=True)))
    assert not vd.passive and vd.min_re < 0.0


def test_observer_model_matches_core_mrfob():
    """The analysed discrete MR-FOB and the core's MRFOB.update agree to 1e-12 on one sequence."""
    rng = np.random.default_rng(3)
    for T, f_r in ((5e-4, 0.0), (1e-4, 0.05)):
        p = params(f_r=f_r)
        Phi, B, C, D = observer_discrete_ss(p, T)
        seq = rng.normal(size=(500, 3)) * [1.0, 1.0, 2.0]  # u, tau_e [N m], theta_dot [rad/s]
        core = MRFOB(MRFOBParams(J_r=p.J_r, f_r=p.f_r, omega_q=p.omega_q))
        x = np.zeros(1)
        for u, tau_e, theta_dot in seq:
            ours = float((C @ x + D @ [u, tau_e, theta_dot])[0])
            x = Phi @ x + B @ [u, tau_e, theta_dot]
            theirs = core.update(u, tau_e, theta_dot, T)
            assert abs(ours - theirs) <= 1e-12 * max(1.0, abs(theirs))


@pytest.mark.parametrize('delay', [False, True])
def test_loop_model_matches_stepping_core_observer_on_zoh_plant(delay):
    """Port model (env. port) equals a tick-by-tick loop of MRFOB.update on a ZOH plant to 1e-10.

    The plant is discretised here with scipy.signal.cont2discrete, with an integrator of -tau_e
    so that the interval average of the port output is (eta[k+1] - eta[k]) / T.
    """
    T = 5e-4
    p = params()
    # States theta_dot, delta, eta; inputs tau_m, q_dot.
    A = np.array([[0.0, -K / J_M, 0.0], [1.0, 0.0, 0.0], [0.0, -K, 0.0]])
    B = np.array([[1.0 / J_M, 0.0], [0.0, -1.0], [0.0, 0.0]])
    Phi, Gam, *_ = scipy.signal.cont2discrete((A, B, np.eye(3), np.zeros((3, 2))), T)
    rng = np.random.default_rng(5)
    q_dot = rng.normal(size=400)
    core = MRFOB(MRFOBParams(J_r=p.J_r, f_r=p.f_r, omega_q=p.omega_q))
    x = np.zeros(3)
    applied = 0.0
    y_loop = []
    for qd in q_dot:
        tau_e, theta_dot = K * x[1], x[0]
        tau_m = core.update(0.0, tau_e, theta_dot, T)
        if delay:
            tau_now, applied = applied, tau_m
        else:
            tau_now = tau_m
        x_next = Phi @ x + Gam @ [tau_now, qd]
        y_loop.append((x_next[2] - x[2]) / T)
        x = x_next
    m = port_model(p, ENV_OPEN, Sampling(T, delay))
    _, y_model, _ = scipy.signal.dlsim((m.Phi, m.Bd, m.Cd, m.Dd, T), q_dot)
    np.testing.assert_allclose(y_model[:, 0], y_loop, rtol=1e-10,
                               atol=1e-10 * np.abs(y_loop).max())
