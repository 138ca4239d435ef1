"""Continuous-time passivity verdicts: boundaries of Lemmas 1-4, terminations, the guard API."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.optimize

from mrfob_control.core.passivity import (
    PORTS,
    Case,
    ControlOpen,
    EnvironmentLocked,
    FrictionFree,
    FrictionViscous,
    PDClosed,
    SpringEndFree,
    SystemParams,
    check_mrfob_parameters,
    check_port,
    guard,
    jr_margin,
    port_model,
    positivity,
    sampled_guard_cases,
    standard_cases,
)
from passivity_cases import CTRL_LOCKED, ENV_OPEN, J_M, K, WQ



def verdict(case, J_r, f_r=0.0, omega_q=WQ, **kw):
    return check_port(port_model(SystemParams(J_M, K, J_r, f_r, omega_q), case), **kw)


@pytest.mark.parametrize('case', [ENV_OPEN, CTRL_LOCKED], ids=['environment', 'control'])
def test_lemma1_boundary(case):
    """J_r = J_m (1 + 1e-6) is passive and J_r = J_m (1 - 1e-3) is not (no friction, f_r = 0)."""
    assert verdict(case, J_M * (1 + 1e-6)).passive
    v = verdict(case, J_M * (1 - 1e-3))
    assert not v.passive
    assert 'Lemma 1, eq. 3' in v.reason
    assert f'J_r = {J_M * (1 - 1e-3):.4g} kg m^2 < J_m = {J_M:.4g} kg m^2' in v.reason


def test_lemma1_equality_is_lossless():
    """At J_r = J_m exactly Z_q = k s / (s^2 + k/J_m): poles on the axis, Re = 0, passive."""
    v = verdict(ENV_OPEN, J_M)
    assert v.passive and v.min_re == 0.0
    axis = [p for p in v.poles if abs(p.real) < 1e-6]
    np.testing.assert_allclose(sorted(abs(p.imag) for p in axis), [math.sqrt(K / J_M)] * 2,
                               rtol=1e-9)


@pytest.mark.parametrize('J_r', [0.5 * J_M, 0.9 * J_M])
def test_lemma4_boundary_on_both_sides(J_r):
    """f_m = (J_m - J_r) w_q (1 + 1e-6) keeps both ports passive; (1 - 1e-3) does not."""
    f_crit = (J_M - J_r) * WQ
    for port_case in (ENV_OPEN, CTRL_LOCKED):
        ok = Case(port_case.port, environment=port_case.environment, control=port_case.control,
                  friction=FrictionViscous(f_crit * (1 + 1e-6)))
        bad = Case(port_case.port, environment=port_case.environment,
                   control=port_case.control, friction=FrictionViscous(f_crit * (1 - 1e-3)))
        assert verdict(ok, J_r).passive
        v = verdict(bad, J_r)
        assert not v.passive and 'Lemma 4, eq. 17' in v.reason


def test_lemma3_fr_does_not_relax_the_bound():
    """With f_r > 0 passivity still needs J_r >= J_m: margin equals J_m to 1e-8 for f_r = 0.3."""
    for case in (ENV_OPEN, CTRL_LOCKED):
        m = jr_margin(SystemParams(J_M, K, J_M, 0.3, WQ), case)
        assert m.J_r_max is None and m.interval
        assert m.J_r_min == pytest.approx(J_M, rel=1e-8)
        assert verdict(case, 1.05 * J_M, f_r=0.3).passive


def test_margin_matches_closed_form_with_viscous_friction():
    """Margin of the environment port with tau_frc = f_m theta_dot is J_m - f_m / w_q."""
    case = Case('environment', control=ControlOpen(), friction=FrictionViscous(2.0))
    m = jr_margin(SystemParams(J_M, K, J_M, 0.0, WQ), case)
    assert m.J_r_min == pytest.approx(J_M - 2.0 / WQ, rel=1e-8)


def test_friction_port_spring_free_passive_for_any_jr():
    """Spring end free: Y = 1/(J_m s + J_r w_q) is passive for J_r = J_m/100 up to 100 J_m."""
    for ratio in (0.01, 0.5, 1.0, 1.1, 100.0):
        for ctrl in (ControlOpen(), PDClosed()):
            case = Case('friction', environment=SpringEndFree(), control=ctrl)
            v = verdict(case, ratio * J_M)
            assert v.passive
            assert v.min_re >= 0.0


def test_friction_port_environment_locked_never_passive():
    """Environment locked: Re[Y] < 0 below sqrt(k/J_r) for every J_r, with or without the PD."""
    for ratio in (0.5, 1.0, 1.1, 2.0, 10.0):
        J_r = ratio * J_M
        v = verdict(Case('friction', environment=EnvironmentLocked(), control=ControlOpen()),
                    J_r)
        assert not v.passive and v.min_re < 0.0
        if v.stable:
            assert v.w_min < math.sqrt(K / J_r)
        vpd = verdict(Case('friction', environment=EnvironmentLocked(), control=PDClosed()),
                      J_r)
        assert not vpd.passive and vpd.min_re < 0.0
    m = jr_margin(SystemParams(J_M, K, J_M, 0.0, WQ),
                  Case('friction', environment=EnvironmentLocked(), control=ControlOpen()))
    assert m.J_r_min is None


def test_min_re_locked_friction_port_closed_form():
    """Min of Re[Y] = -w^2 alpha/(alpha^2+beta^2) (minimised by scipy) agrees to 1e-8."""
    J_r = 1.1 * J_M
    v = verdict(Case('friction', environment=EnvironmentLocked(), control=ControlOpen()), J_r)

    def re(w):
        alpha = K * WQ - J_r * WQ * w**2
        beta = K * w - J_M * w**3
        return -w**2 * alpha / (alpha**2 + beta**2)

    ws = np.linspace(1.0, 40.0, 100001)
    w0 = ws[np.argmin(re(ws))]
    best = scipy.optimize.minimize_scalar(re, bounds=(w0 - 1e-3, w0 + 1e-3), method='bounded',
                                          options={'xatol': 1e-12})
    assert v.min_re == pytest.approx(best.fun, rel=1e-8)
    assert v.w_min == pytest.approx(best.x, rel=1e-5)


def test_pd_closed_environment_port_allows_smaller_jr():
    """With the PD closed the environment port stays passive below J_m (margin < J_m)."""
    case = Case('environment', control=PDClosed(), friction=FrictionFree())
    m = jr_margin(SystemParams(J_M, K, J_M, 0.0, WQ), case)
    assert m.J_r_min is not None and m.J_r_min < 0.2 * J_M
    assert verdict(case, 1.01 * m.J_r_min).passive
    assert not verdict(case, 0.99 * m.J_r_min).passive


def test_positivity_exact_against_dense_grid():
    """The polynomial sign test agrees with a dense grid on random stable rational functions."""
    rng = np.random.default_rng(7)
    agree = 0
    for _ in range(200):
        poles = -rng.uniform(0.1, 10.0, 3)
        den = np.poly(poles)
        num = rng.normal(size=3)
        ws = np.logspace(-3, 3, 20001)
        grid_min = (np.polyval(num, 1j * ws) / np.polyval(den, 1j * ws)).real.min()
        res = positivity(num, den)
        if abs(grid_min) > 1e-6:
            assert res.nonnegative == (grid_min > 0.0)
            agree += 1
    assert agree > 150


def test_standard_cases_cover_the_issue():
    """The default set has the six termination pairs of the issue plus the PD environment port."""
    descr = {(c.port, c.describe()) for c in standard_cases()}
    assert ('environment', 'control port open (nu = 0); no friction (tau_frc = 0)') in descr
    assert ('control', 'environment locked (q_dot = 0); no friction (tau_frc = 0)') in descr
    for env in ('spring end free (tau_e = 0)', 'environment locked (q_dot = 0)'):
        assert ('friction', f'{env}; control port open (nu = 0)') in descr
        assert any(p == 'friction' and d.startswith(env + '; PD closed') for p, d in descr)
    assert len(standard_cases(f_m=0.1)) == len(standard_cases()) + 2


def test_guard_accepts_and_rejects_with_reason():
    """The guard accepts J_r = 1.1 J_m and rejects 0.9 J_m naming Lemma 1.

    Its speed is a figure of benchmarks/bench_core.py (a timed assertion failed under load).
    """
    ok = check_mrfob_parameters(J_M, K, 1.1 * J_M, 0.0, WQ)
    assert ok.passive and ok.reason.startswith('all ')
    bad = check_mrfob_parameters(J_M, K, 0.126, 0.0, WQ)
    assert not bad.passive
    assert 'J_r = 0.126 kg m^2 < J_m = 0.14 kg m^2 (Lemma 1, eq. 3)' in bad.reason
    assert 'control port open (nu = 0)' in bad.reason  # the termination is printed
    lemma4 = check_mrfob_parameters(J_M, K, 0.126, 0.0, WQ, f_m=0.01)
    assert not lemma4.passive and 'Lemma 4' in lemma4.reason
    assert check_mrfob_parameters(J_M, K, 0.126, 0.0, WQ, f_m=9.0).passive  # > 8.80


def test_guard_rule_unstable_refuses_continuous_decides_sampled_warns():
    """guard: an unstable sampled loop is refused first; continuous decides; sampled only warns.

    J_r omega_q T > 2 J_m, where the sampled environment port stops being passive, is where
    the sampled loop diverges (the same pole): such a set is refused, not warned about.
    """
    T, fast = 5e-4, 2 * math.pi * 1000  # 0.154 * 6283 * 5e-4 = 0.48 > 2 J_m = 0.28
    unstable = guard(J_M, K, 0.154, 0.0, fast, sample_period=T)
    assert unstable.passive and unstable.continuous == check_mrfob_parameters(J_M, K, 0.154, 0.0,
                                                                              fast)
    assert unstable.sampled == check_mrfob_parameters(J_M, K, 0.154, 0.0, fast, sample_period=T,
                                                      cases=sampled_guard_cases())
    assert not unstable.sampled.passive and not unstable.stable
    assert unstable.warning == '' and unstable.reason == unstable.stability.reason
    assert unstable.reason.startswith('sampled loop unstable at 2000 Hz, no delay: pole at z = ')
    stable = guard(J_M, K, 0.154, 0.0, WQ, sample_period=T)
    assert stable.stable and stable.sampled.passive and stable.warning == ''
    # The rule when the sampled-data check alone fails (a stable loop): accepted, warned.
    warned = dataclasses.replace(stable, sampled=unstable.sampled)
    assert warned.passive and warned.stable
    assert warned.warning.startswith('passive in continuous time, but not at 2000 Hz sampled-data')
    assert warned.reason == warned.warning
    rejected = guard(J_M, K, 0.126, 0.0, WQ, sample_period=T)
    assert not rejected.passive and rejected.warning == ''
    assert rejected.reason == check_mrfob_parameters(J_M, K, 0.126, 0.0, WQ).reason
    accepted = guard(J_M, K, 0.154, 0.0, WQ, pd=PDClosed(P=7.0, D=0.2))
    assert accepted.passive and accepted.sampled is None and accepted.warning == ''
    assert accepted.continuous == check_mrfob_parameters(J_M, K, 0.154, 0.0, WQ,
                                                         pd=PDClosed(P=7.0, D=0.2))


@pytest.mark.parametrize(('kwargs', 'text'), [
    ({'J_m': -0.14}, 'J_m = -0.14 must be > 0'),
    ({'omega_q': 0.0}, 'omega_q = 0.0 must be > 0'),
    ({'J_r': math.nan}, 'J_r = nan must be finite'),
    ({'f_r': -1.0}, 'f_r = -1.0 must be >= 0'),
    ({'sample_period': 0.0}, 'sample_period = 0.0 must be > 0'),
    ({'ports': ('foo',)}, "port = 'foo' must be one of"),
])
def test_guard_rejects_invalid_numbers(kwargs, text):
    """Invalid parameters raise ValueError naming the value and the rule."""
    args = {'J_m': J_M, 'k': K, 'J_r': 0.154, 'f_r': 0.0, 'omega_q': WQ} | kwargs
    with pytest.raises(ValueError, match=text.replace('(', r'\(')):
        check_mrfob_parameters(**args)


def test_report_table_lists_every_case():
    """The table has a header, a rule and one row per verdict, each naming its terminations."""
    rep = check_mrfob_parameters(J_M, K, 0.154, 0.0, WQ, ports=PORTS)
    lines = rep.table().splitlines()
    assert len(lines) == 2 + len(rep.verdicts)
    for v, line in zip(rep.verdicts, lines[2:], strict=True):
        assert line.startswith(v.port) and v.terminations in line


def test_ss2tf_equals_scipys_for_every_standard_port():
    """port.ss2tf (scipy.signal's algorithm, written out) == scipy.signal.ss2tf, bit for bit."""
    import scipy.signal

    from mrfob_control.core.passivity.port import ss2tf
    from mrfob_control.core.passivity.terminations import Sampling

    params = SystemParams(J_M, K, 0.154, 0.26, 125.66)
    models = [port_model(params, c, s) for c in standard_cases(f_m=0.1)
              for s in (None, Sampling(5e-4), Sampling(5e-4, delay=True))]
    rng = np.random.default_rng(4)
    systems = [(m.A, m.B, m.C, m.D) for m in models] + \
        [(m.Phi, m.Bd, m.Cd, m.Dd) for m in models if m.Phi is not None] + \
        [tuple(rng.normal(size=s) for s in ((n, n), (n, 1), (1, n), (1, 1))) for n in (1, 3, 6)]
    for A, B, C, D in systems:
        num, den = ss2tf(A, B, C, D)
        ref_num, ref_den = scipy.signal.ss2tf(A, B, C, D)
        assert np.array_equal(num, ref_num[0]) and np.array_equal(den, ref_den)
    assert len(systems) > 20
