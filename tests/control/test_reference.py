"""Torque reference profiles against their closed forms."""

from __future__ import annotations

import math

from mrfob_control.core.reference import evaluate, ReferenceProfile
import numpy as np
import pytest


def test_paper_square_wave_values():
    """Fig. 7's 0.6 + 0.2 sgn(sin(2 pi 0.2 t)) is 0.8 in the first half period, 0.4 after."""
    profile = ReferenceProfile(kind='square', offset=0.6, amplitude=0.2, frequency=0.2)
    t = np.array([0.1, 1.0, 2.4, 2.6, 4.9, 5.1])
    np.testing.assert_allclose(evaluate(profile, t), [0.8, 0.8, 0.8, 0.4, 0.4, 0.8])


def test_chirp_instantaneous_frequency_reaches_f1_at_t_end():
    """The phase derivative of the chirp is f0 at t = 0 and f1 at t_end (finite difference)."""
    profile = ReferenceProfile(kind='chirp', amplitude=1.0, frequency=0.1, frequency_end=15.0,
                               t_end=15.0)
    # Instantaneous frequency from the unwrapped phase of the analytic form.
    def phase(t):
        return 2 * math.pi * (0.1 * t + (15.0 - 0.1) * t**2 / (2 * 15.0))
    h = 1e-6
    f_end = (phase(15.0 + h) - phase(15.0 - h)) / (2 * h) / (2 * math.pi)
    assert f_end == pytest.approx(15.0, rel=1e-6)
    t = np.linspace(0.0, 15.0, 1001)
    np.testing.assert_allclose(evaluate(profile, t), np.sin(phase(t)), atol=1e-12)


def test_step_sine_constant_and_scalar_input():
    """Scalars give floats; step switches at t_step; sine matches numpy's sine."""
    step = ReferenceProfile(kind='step', offset=0.1, amplitude=0.5, t_step=1.0)
    assert evaluate(step, 0.999) == pytest.approx(0.1)
    assert evaluate(step, 1.0) == pytest.approx(0.6)
    assert isinstance(evaluate(step, 2.0), float)
    sine = ReferenceProfile(kind='sine', offset=0.2, amplitude=0.3, frequency=0.5)
    t = np.linspace(0, 4, 50)
    np.testing.assert_allclose(evaluate(sine, t), 0.2 + 0.3 * np.sin(np.pi * t))
    assert evaluate(ReferenceProfile(offset=0.7), 123.0) == pytest.approx(0.7)


@pytest.mark.parametrize(('fields', 'message'), [
    ({'kind': 'triangle'}, 'kind'),
    ({'frequency': -1.0}, 'frequency'),
    ({'offset': float('nan')}, 'offset'),
    ({'amplitude': float('inf')}, 'amplitude'),
    ({'kind': 'chirp', 't_end': 0.0}, 't_end'),
    ({'offset': 'high'}, 'offset'),
])
def test_invalid_profiles_are_rejected_naming_the_field(fields, message):
    """Every invalid value raises ValueError whose text names the offending field."""
    with pytest.raises(ValueError, match=message):
        ReferenceProfile(**fields)


def test_from_dict_round_trip_and_unknown_keys():
    """from_dict(to_dict(p)) == p; an unknown key is an error naming it."""
    profile = ReferenceProfile(kind='sine', amplitude=1, frequency=2)
    assert ReferenceProfile.from_dict(profile.to_dict()) == profile
    with pytest.raises(ValueError, match='phase'):
        ReferenceProfile.from_dict({'kind': 'sine', 'phase': 1.0})
