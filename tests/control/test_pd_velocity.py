"""PD with filtered derivative and the velocity estimator: hand-computed values and bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_control.core.pd import PDController, PDParams
from mrfob_control.core.velocity import VelocityEstimator, VelocityParams

T = 5e-4


def test_pd_hand_computed_values():
    """Passes if u matches tau_ref + P e + D d with d = (1 - a)(e1 - e0)/T on the second step."""
    pd = PDController(PDParams(P=5.0, D=0.1, omega_d=2 * math.pi * 100))
    assert pd.update(0.6, 0.0, T) == pytest.approx(0.6 + 5.0 * 0.6)  # no kick at start
    a = math.exp(-2 * math.pi * 100 * T)
    d = (1 - a) * ((0.6 - 0.1) - 0.6) / T
    assert pd.update(0.6, 0.1, T) == pytest.approx(0.6 + 5.0 * 0.5 + 0.1 * d, rel=1e-12)


def test_pd_derivative_is_exact_on_ramps():
    """Passes if the filtered derivative of a ramp error converges to its slope (no bias)."""
    pd = PDController(PDParams(P=0.0, D=1.0))
    out = [pd.update(0.0, -0.3 * k * T, T) for k in range(400)]
    assert out[-1] == pytest.approx(0.3, rel=1e-9)


def test_pd_derivative_gain_is_bounded_on_noise():
    """Passes if a +-1 error at Nyquist settles to |d| = 2(1-a)/(T(1+a)) <= omega_d << 2/T."""
    wd = 2 * math.pi * 100
    pd = PDController(PDParams(P=0.0, D=1.0, omega_d=wd))
    out = np.array([pd.update(0.0, (-1.0) ** k, T) for k in range(2000)])
    a = math.exp(-wd * T)
    steady = np.max(np.abs(out[1000:]))
    assert steady == pytest.approx(2 * (1 - a) / (T * (1 + a)), rel=1e-9)
    assert steady <= wd
    assert steady < 0.2 * 2.0 / T  # the raw backward difference would give 2/T


def test_velocity_estimator_on_constant_velocity():
    """Passes if theta = 2 t gives an estimate converging to 2 rad/s, zero at the first sample."""
    est = VelocityEstimator(VelocityParams(omega_v=2 * math.pi * 200))
    out = [est.update(2.0 * k * T, T) for k in range(200)]
    assert out[0] == 0.0
    assert out[-1] == pytest.approx(2.0, rel=1e-9)


@pytest.mark.parametrize(('factory', 'name'), [
    (lambda: PDParams(P=-1.0), 'P'),
    (lambda: PDParams(D=float('nan')), 'D'),
    (lambda: PDParams(omega_d=0.0), 'omega_d'),
    (lambda: VelocityParams(omega_v=-5.0), 'omega_v'),
])
def test_invalid_pd_and_velocity_parameters(factory, name):
    """Passes if invalid gains raise ValueError naming the field."""
    with pytest.raises(ValueError, match=name):
        factory()
