"""The identification's parts against closed forms and independent computations."""

from __future__ import annotations

import math

from mrfob_tools.identification.fit import FitResult
from mrfob_tools.identification.lugre import lugre_bristle
from mrfob_tools.identification.record import ActuatorRecord
from mrfob_tools.identification.signals import cutoff_hz, prepare, smoothing_kernel
from mrfob_tools.identification.static_models import fit_static
import numpy as np
import pytest
from scipy import integrate, signal


def test_kernel_makes_the_savitzky_golay_second_derivative_exactly():
    """savgol_filter(theta, deriv=2) = K * second difference of theta (interior, 1e-9)."""
    T, w = 5e-4, 161
    rng = np.random.default_rng(0)
    theta = np.cumsum(np.cumsum(rng.standard_normal(4000))) * 1e-6
    K = smoothing_kernel(w, T)
    assert K.size == w - 2 and K.sum() == pytest.approx(1.0) and K.min() > 0.0
    sg = signal.savgol_filter(theta, w, 3, deriv=2, delta=T)
    d2 = (theta[2:] - 2 * theta[1:-1] + theta[:-2]) / T**2
    ours = np.convolve(d2, K, mode='valid')  # centred at samples 1 + (w - 2) // 2 ...
    h = w // 2
    scale = np.max(np.abs(sg[h:-h]))
    np.testing.assert_allclose(ours, sg[h:-h], atol=1e-9 * scale)
    # The reported cut-off is where the kernel's gain falls to 1 / sqrt(2).
    fc = cutoff_hz(K, T)
    _, h_fc = signal.freqz(K, worN=[fc], fs=1 / T)
    assert abs(h_fc[0]) == pytest.approx(1 / math.sqrt(2), abs=2e-3)


def test_noise_estimate_matches_the_noise_left_after_filtering():
    """sigma_v from the data equals the std of (filtered noisy - filtered exact) within 10 %."""
    T = 1e-3
    t = np.arange(20_000) * T
    v = 0.5 * np.sin(2 * np.pi * 0.3 * t)
    rng = np.random.default_rng(2)
    noisy = v + 2e-3 * rng.standard_normal(t.size)
    n = t.size

    def record(x):
        return ActuatorRecord('test', t, np.cumsum(x) * T, x, np.zeros(n), np.zeros(n),
                              np.zeros(n, bool), np.zeros(n, bool))

    a, b = prepare(record(noisy)), prepare(record(v))
    h = a.half + 1
    empirical = float(np.std((a.v - b.v)[h:-h]))
    assert a.sigma_v == pytest.approx(empirical, rel=0.10)
    assert a.sigma_a == pytest.approx(float(np.std((a.a - b.a)[h:-h])), rel=0.10)


def test_linear_fit_intervals_cover_the_truth_at_their_level():
    """Coulomb + viscous on white-noise data: the 95 % interval of f_c covers it 88-100 of 100."""
    rng = np.random.default_rng(4)
    covered = 0
    for _ in range(100):
        v = rng.choice([-1, 1], 400) * rng.uniform(0.01, 2.0, 400)
        a = rng.normal(0.0, 5.0, 400)
        F = 0.14 * a + 0.4 * np.sign(v) + 0.26 * v + 0.01 + rng.normal(0.0, 0.02, 400)
        fit = fit_static('coulomb_viscous', v, a, F)
        lo, hi = fit.interval('f_c')
        covered += lo <= 0.4 <= hi
        assert fit.tau_int < 1.5  # white residuals: no inflation to speak of
    assert 88 <= covered <= 100


def test_stribeck_fit_recovers_exact_data():
    """Noise-free eq. (21) data: every parameter back to 1e-6 relative (v_s from a grid start)."""
    rng = np.random.default_rng(5)
    v = rng.choice([-1, 1], 600) * np.geomspace(1e-3, 2.0, 600)
    a = rng.normal(0.0, 3.0, 600)
    g = 0.3 + (0.45 - 0.3) * np.exp(-(v / 0.02) ** 2)
    F = 0.1 * a + g * np.sign(v) + 0.05 * v - 0.002
    fit = fit_static('stribeck', v, a, F)
    want = {'J_m': 0.1, 'f_c': 0.3, 'f_s': 0.45, 'v_s': 0.02, 'f_m': 0.05, 'tau_0': -0.002}
    for name, value in want.items():
        assert fit[name] == pytest.approx(value, rel=1e-6, abs=1e-9), name
    assert isinstance(fit, FitResult) and fit.rmse < 1e-9


def test_bristle_kernel_matches_an_ode_solver():
    """The bristle z of eq. (18) along a theta'(t): the exact-step kernel equals solve_ivp."""
    T = 2e-4
    t = np.arange(0.0, 4.0, T)
    v = 0.05 * np.sin(2 * np.pi * 0.5 * t) + 0.02 * np.sin(2 * np.pi * 3.1 * t)
    s0, fc, fs, vs = 260.0, 0.4, 0.5, 0.1
    z, z_dot = lugre_bristle(v, T, s0, fc, fs, vs)

    def rhs(tt, y):
        vv = np.interp(tt, t, v)
        g = fc + (fs - fc) * math.exp(-(vv / vs) ** 2)
        return [vv - s0 * abs(vv) * y[0] / g]

    ref = integrate.solve_ivp(rhs, (0.0, t[-1]), [0.0], t_eval=t, rtol=1e-9, atol=1e-12,
                              max_step=T).y[0]
    assert np.max(np.abs(z - ref)) < 1e-3 * np.max(np.abs(ref))
    g = fc + (fs - fc) * np.exp(-(v / vs) ** 2)
    np.testing.assert_allclose(z_dot, v - s0 * np.abs(v) * z / g, rtol=0, atol=1e-12)
    assert np.max(np.abs(z)) == pytest.approx(fs / s0, rel=0.1)  # saturates near g / sigma_0
