"""Symbolic derivation of the MR-FOB port impedances from eqs. (1)-(2) (sympy).

The derivation is compared with the implemented transfer functions and with each printed
formula (5), (7), (9), (10), (12), (13), (14), (15), (16) of the paper. Where the print does not
follow from the model, the test asserts what the derivation gives (see docs/passivity.md).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import sympy as sp

from mrfob_control.core.passivity import (
    Case,
    ControlOpen,
    EnvironmentImpedance,
    EnvironmentLocked,
    FrictionFree,
    FrictionViscous,
    PDClosed,
    SpringEndFree,
    SystemParams,
    port_model,
)

s = sp.Symbol('s')
w = sp.Symbol('omega', positive=True)
J_m, k, J_r, w_q = sp.symbols('J_m k J_r omega_q', positive=True)
f_r, f_m, P, D, w_d = sp.symbols('f_r f_m P D omega_d', nonnegative=True)
J_e, d_e, k_e = sp.symbols('J_e d_e k_e', positive=True)


@functools.cache
def derive(port: str, env: str = 'locked', control: str = 'open',
           friction: str = 'none') -> sp.Expr:
    """Solve eqs. (1)-(2) in the Laplace domain for the port map, other ports terminated."""
    th, tm, te, that, u, tf, inp = sp.symbols('th tm te that u tf inp')
    Q = w_q / (s + w_q)
    eqs = [
        sp.Eq(J_m * s * th, tm - te - tf),  # eq. (1), th = theta_dot
        sp.Eq(tm, u - ((J_r * s + f_r) * th - (tm - te)) * Q),  # eq. (2), as printed
    ]
    qd = inp if port == 'environment' else None
    if port == 'environment':
        eqs.append(sp.Eq(s * te, k * (th - qd)))  # tau_e = k (theta - q)
    elif env == 'locked':
        eqs.append(sp.Eq(s * te, k * th))
    elif env == 'free':
        eqs.append(sp.Eq(te, 0))
    elif env == 'impedance':  # tau_e = (J_e s^2 + d_e s + k_e) q, q_dot = s q
        qd = sp.Symbol('qd')
        eqs += [sp.Eq(s * te, k * (th - qd)), sp.Eq(te, (J_e * s + d_e + k_e / s) * qd)]
    if port == 'control':
        eqs.append(sp.Eq(u, s * inp))  # nu_dot = u
    elif control == 'open':
        eqs.append(sp.Eq(u, 0))
    else:  # PD with tau_ref = 0 and a first-order derivative filter
        eqs.append(sp.Eq(u, -(P + D * w_d * s / (s + w_d)) * te))
    if port == 'friction':
        eqs.append(sp.Eq(tf, -inp))  # port input is -tau_frc
    elif friction == 'none':
        eqs.append(sp.Eq(tf, 0))
    else:
        eqs.append(sp.Eq(tf, f_m * th))
    unknowns = [th, tm, te, that, u, tf]
    if env == 'impedance' and port != 'environment':
        unknowns.append(qd)
    eqs.append(sp.Eq(that, tm - u))
    sol = sp.solve(eqs, unknowns, dict=True)[0]
    out = {'environment': -sol[te], 'control': sol[te], 'friction': sol[th]}[port]
    return sp.factor(sp.simplify(out / inp))


def real_part(Z: sp.Expr) -> sp.Expr:
    """Re[Z(j w)] for real w of a rational Z with real coefficients: (Z(jw) + Z(-jw)) / 2."""
    return sp.simplify((Z.subs(s, sp.I * w) + Z.subs(s, -sp.I * w)) / 2)


def same(a: sp.Expr, b: sp.Expr) -> bool:
    return sp.simplify(sp.together(a - b)) == 0


# Printed formulas (paper, Section III).
ALPHA = k * w_q - J_r * w_q * w**2
BETA = k * w - J_m * w**3
EQ5 = k * (J_m * s**2 + J_r * w_q * s) / (J_m * s**3 + J_r * w_q * s**2 + k * s + k * w_q)
EQ7 = (-k * J_m * w**2 * ALPHA + k * J_r * w_q * w * BETA) / (ALPHA**2 + BETA**2)
EQ9 = k * s * (s + w_q) / (J_m * s**3 + J_r * w_q * s**2 + k * s + k * w_q)
EQ10 = (-k * w**2 * ALPHA + k * w * w_q * BETA) / (ALPHA**2 + BETA**2)
EQ12 = (s + 2 * w_q) / (s * (J_m * s + (J_m * w_q + J_r * w_q)))
EQ13 = w_q * (J_r - J_m) / (w**2 * J_m**2 + w_q**2 * (J_m + J_r)**2)
DEN14 = J_m * s**3 + J_r * w_q * s**2 + (k + f_r * w_q) * s + k * w_q
EQ14 = (J_m * k * s**2 + J_r * k * w_q * s + f_r * k * w_q) / DEN14
EQ15 = k * s * (s + w_q) / DEN14
EQ16 = (s + 2 * w_q) / (J_m * s**2 + (J_m + J_r) * w_q * s + f_r)


def test_environment_port_matches_eq5_and_eq14():
    """Derived Z_q (control open, no friction) equals eq. (5) at f_r = 0 and eq. (14)."""
    Z = derive('environment', control='open')
    assert same(Z, EQ14)
    assert same(Z.subs(f_r, 0), EQ5)


def test_control_port_matches_eq9_and_eq15():
    """Derived Z_nu (environment locked, no friction) equals eq. (9) at f_r = 0 and eq. (15)."""
    Z = derive('control', env='locked')
    assert same(Z, EQ15)
    assert same(Z.subs(f_r, 0), EQ9)


def test_eq4_sign_of_the_control_term_is_opposite_to_the_derivation():
    """With both ports live, -tau_e = Z_q q_dot - Z_nu nu: eq. (4)'s '+ Z_nu nu' is a sign slip."""
    th, tm, te, qd, nu = sp.symbols('th tm te qd nu')
    Q = w_q / (s + w_q)
    sol = sp.solve([sp.Eq(J_m * s * th, tm - te),
                    sp.Eq(tm, s * nu - (J_r * s * th - (tm - te)) * Q),
                    sp.Eq(s * te, k * (th - qd))], [th, tm, te], dict=True)[0]
    minus_tau_e = sp.expand(-sol[te])
    assert same(minus_tau_e.coeff(qd), EQ5)
    assert same(minus_tau_e.coeff(nu), -EQ9)


def test_real_parts_match_eq7_and_eq10():
    """Re of the derived Z_q and Z_nu equal eqs. (7) and (10) with the printed alpha, beta."""
    assert same(real_part(derive('environment').subs(f_r, 0)), EQ7)
    assert same(real_part(derive('control').subs(f_r, 0)), EQ10)


def test_lemma1_and_lemma3_real_parts_and_routh_condition():
    """Re numerators are k^2 w_q (f_r w_q + (J_r - J_m) w^2) and k w_q w^2 (same); Routh J_r > J_m.

    So eqs. (3), (6), (8) follow: Re >= 0 for all w iff J_r >= J_m (any f_r >= 0), and the
    cubic is Hurwitz iff J_r (k + f_r w_q) > J_m k, i.e. J_r > J_m at f_r = 0.
    """
    den = sp.expand(DEN14.subs(s, sp.I * w) * DEN14.subs(s, -sp.I * w))
    re_env = k**2 * w_q * (f_r * w_q + (J_r - J_m) * w**2) / den
    re_ctrl = k * w_q * w**2 * (f_r * w_q + (J_r - J_m) * w**2) / den
    assert same(real_part(derive('environment')), re_env)
    assert same(real_part(derive('control')), re_ctrl)
    a3, a2, a1, a0 = sp.Poly(DEN14, s).all_coeffs()
    assert same(a2 * a1 - a3 * a0, w_q * (J_r * (k + f_r * w_q) - J_m * k))


def test_lemma4_viscous_friction_acts_as_extra_reference_inertia():
    """With tau_frc = f_m theta_dot, Z_q and Z_nu are those of f_m = 0 with J_r -> J_r + f_m/w_q.

    Hence eq. (17), f_m >= (J_m - J_r) w_q, is necessary and sufficient (f_r = 0): Lemma 4 holds.
    """
    for port in ('environment', 'control'):
        Z = derive(port, env='locked', control='open', friction='viscous')
        Z0 = derive(port, env='locked', control='open').subs(J_r, J_r + f_m / w_q)
        assert same(Z, Z0)


def test_friction_port_does_not_follow_eq12_eq16():
    """Derived friction-port admittances differ from eqs. (12) and (16); assert what they are.

    Spring end free: Y = s / (J_m s^2 + J_r w_q s + f_r w_q) (= 1/(J_m s + J_r w_q) at f_r = 0);
    environment locked: Y = s^2 / (J_m s^3 + J_r w_q s^2 + (k + f_r w_q) s + k w_q).
    """
    Y_free = derive('friction', env='free', control='open')
    Y_locked = derive('friction', env='locked', control='open')
    assert same(Y_free, s / (J_m * s**2 + J_r * w_q * s + f_r * w_q))
    assert same(Y_locked, s**2 / DEN14)
    for Y in (Y_free, Y_locked):
        assert not same(Y, EQ16)
        assert not same(Y.subs(f_r, 0), EQ12)
    # The PD closed does not change the free-end admittance (tau_e = 0 leaves u = 0).
    assert same(derive('friction', env='free', control='pd'), Y_free)


def test_eq13_follows_from_eq12_but_not_from_the_model():
    """Eq. (13) is Re of the printed eq. (12); the derived free-end Re is J_r w_q/(..) > 0."""
    assert same(real_part(EQ12), EQ13)
    re_free = real_part(derive('friction', env='free').subs(f_r, 0))
    assert same(re_free, J_r * w_q / (J_m**2 * w**2 + J_r**2 * w_q**2))
    assert not same(re_free, EQ13)
    # Environment locked: Re = -w^2 alpha / (alpha^2 + beta^2), negative wherever alpha > 0,
    # i.e. for every w < sqrt(k/J_r): not passive for any J_r (Lemma 2 does not hold there).
    re_locked = real_part(derive('friction', env='locked').subs(f_r, 0))
    assert same(re_locked, -w**2 * ALPHA / (ALPHA**2 + BETA**2))


def test_eq16_is_dimensionally_inconsistent():
    """In eq. (16) f_r [N m s/rad] is added to J_m s^2 [kg m^2/s^2]; the derivation has f_r w_q."""
    Y = derive('friction', env='free')
    _, den = sp.fraction(sp.together(Y))
    assert sp.Poly(den, s).coeff_monomial(1) == f_r * w_q
    assert sp.Poly(sp.fraction(sp.together(EQ16))[1], s).coeff_monomial(1) == f_r


# --- the implementation against the derivation -----------------------------------------------

NUM = {J_m: 0.14, k: 58.0, J_r: 0.154, w_q: 2 * math.pi * 100, f_r: 0.03, f_m: 0.05, P: 5.0,
       D: 0.1, w_d: 2 * math.pi * 150, J_e: 1.0, d_e: 2.0, k_e: 1000.0}

CASES = [
    (Case('environment', control=ControlOpen(), friction=FrictionFree()), ('environment',)),
    (Case('environment', control=ControlOpen(), friction=FrictionViscous(0.05)),
     ('environment', 'locked', 'open', 'viscous')),
    (Case('environment', control=PDClosed(5.0, 0.1, 2 * math.pi * 150),
          friction=FrictionFree()), ('environment', 'locked', 'pd')),
    (Case('control', environment=EnvironmentLocked(), friction=FrictionFree()), ('control',)),
    (Case('control', environment=EnvironmentLocked(), friction=FrictionViscous(0.05)),
     ('control', 'locked', 'open', 'viscous')),
    (Case('control', environment=EnvironmentImpedance(1.0, 2.0, 1000.0), friction=FrictionFree()),
     ('control', 'impedance')),
    (Case('friction', environment=SpringEndFree(), control=ControlOpen()),
     ('friction', 'free', 'open')),
    (Case('friction', environment=SpringEndFree(),
          control=PDClosed(5.0, 0.1, 2 * math.pi * 150)), ('friction', 'free', 'pd')),
    (Case('friction', environment=EnvironmentLocked(), control=ControlOpen()),
     ('friction', 'locked', 'open')),
    (Case('friction', environment=EnvironmentLocked(),
          control=PDClosed(5.0, 0.1, 2 * math.pi * 150)), ('friction', 'locked', 'pd')),
    (Case('friction', environment=EnvironmentImpedance(1.0, 2.0, 1000.0), control=ControlOpen()),
     ('friction', 'impedance', 'open')),
]


@pytest.mark.parametrize(('case', 'key'), CASES, ids=[c[0].describe() for c in CASES])
def test_implementation_equals_derivation(case, key):
    """num_impl * den_sym == num_sym * den_impl coefficient-wise to 1e-10 of the products' size."""
    params = SystemParams(J_m=NUM[J_m], k=NUM[k], J_r=NUM[J_r], f_r=NUM[f_r],
                          omega_q=NUM[w_q])
    model = port_model(params, case)
    Z = sp.together(derive(*key).subs(NUM))
    n_sym, d_sym = (np.array([float(c) for c in sp.Poly(sp.expand(p), s).all_coeffs()])
                    for p in sp.fraction(Z))
    lhs = np.polymul(model.num, d_sym)
    rhs = np.polymul(n_sym, model.den)
    size = np.polymul(abs(model.num), abs(d_sym)) + np.polymul(abs(n_sym), abs(model.den))
    n = max(len(lhs), len(rhs))
    diff = np.pad(lhs, (n - len(lhs), 0)) - np.pad(rhs, (n - len(rhs), 0))
    size = np.pad(size, (n - len(size), 0))
    assert np.all(np.abs(diff) <= 1e-10 * size.max())
    # And pointwise on the imaginary axis, through the state model itself.
    ws = np.array([0.3, 7.0, 20.0, 150.0, 3000.0])
    f = sp.lambdify(s, Z, 'numpy')
    np.testing.assert_allclose(model.frequency_response(ws), f(1j * ws), rtol=1e-9)
