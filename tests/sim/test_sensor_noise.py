"""Measurement noise of the simulated sensors: its statistics, its repeatability, its rules."""

from __future__ import annotations

import math

from mrfob_sim.core.sensor_noise import SensorNoise, SensorNoiseParams
import numpy as np
import pytest


def test_noise_has_the_stated_std_zero_mean_and_is_independent_per_channel():
    """Over 20,000 samples each channel's std is within 3 % of its setting, means ~0."""
    noise = SensorNoise(SensorNoiseParams(theta=1e-4, theta_dot=2e-3, tau_e=5e-3, seed=3))
    n = 20_000
    out = np.array([noise.measure(k, 1.0, -2.0, 0.5) for k in range(n)])
    err = out - np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(err.std(axis=0), [1e-4, 2e-3, 5e-3], rtol=0.03)
    # Mean within 4 standard errors of zero.
    assert np.all(np.abs(err.mean(axis=0)) < 4 * np.array([1e-4, 2e-3, 5e-3]) / math.sqrt(n))
    corr = np.corrcoef(err.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.03)


def test_a_repeated_key_repeats_the_draw_and_a_seed_repeats_the_sequence():
    """Re-sending sample k gives the same noise; the same seed gives the same sequence."""
    a = SensorNoise(SensorNoiseParams(tau_e=1.0, seed=7))
    b = SensorNoise(SensorNoiseParams(tau_e=1.0, seed=7))
    first = a.measure(10, 0.0, 0.0, 0.0)
    assert a.measure(10, 0.0, 0.0, 0.0) == first  # a re-sent sample
    assert b.measure(10, 0.0, 0.0, 0.0) == first
    assert a.measure(11, 0.0, 0.0, 0.0) != first
    other = SensorNoise(SensorNoiseParams(tau_e=1.0, seed=8)).measure(10, 0.0, 0.0, 0.0)
    assert other != first


def test_without_noise_the_values_pass_unchanged():
    """All standard deviations 0 (the default): exact values, bit for bit."""
    noise = SensorNoise()
    assert not noise.params.enabled
    assert noise.measure(0, 0.1, 0.2, 0.3) == (0.1, 0.2, 0.3)


@pytest.mark.parametrize(('fields', 'message'), [
    ({'theta': -1e-4}, 'theta = -0.0001 must be >= 0'),
    ({'tau_e': math.nan}, 'tau_e = nan must be finite'),
    ({'seed': -1}, 'seed'),
    ({'seed': 1.5}, 'seed'),
])
def test_invalid_noise_settings_are_rejected(fields, message):
    """Negative or non-finite deviations and non-integer seeds raise naming the field."""
    with pytest.raises(ValueError, match=message):
        SensorNoiseParams(**fields)
