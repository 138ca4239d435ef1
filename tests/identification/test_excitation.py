"""The identification excitation: plateaus at tau_ref / d_e in both directions, any friction."""

from __future__ import annotations

import dataclasses

from mrfob_control.core.friction import friction_from_preset
from mrfob_tools.identification.excitation import COMPRESSED, ExcitationParams, \
    reference_table, speed_levels
from mrfob_tools.identification.protocol import protocol_scenario
from mrfob_tools.offline.runner import simulate
import numpy as np
import pytest


def _plateaus(p):
    """(t0, t1, tau_ref) of every hold of a non-zero level longer than 0.2 s."""
    t, tau = reference_table(p)
    return [(t[i], t[i + 1], tau[i]) for i in range(len(t) - 1)
            if tau[i] == tau[i + 1] and tau[i] != 0.0 and t[i + 1] - t[i] >= 0.2]


def test_plateaus_cover_a_log_range_of_speeds_in_both_directions():
    """Each speed of geomspace(v_min, v_max) is held at +d_e v and at -d_e v for ``hold`` s."""
    p = ExcitationParams()
    speeds = speed_levels(p)
    np.testing.assert_allclose(speeds, np.geomspace(2e-3, 2.0, 14))
    held = _plateaus(p)
    for sign in (1.0, -1.0):
        for v in speeds:
            hits = [h for h in held if h[2] == pytest.approx(sign * p.d_e * v, rel=1e-12)]
            assert hits and any(h[1] - h[0] == pytest.approx(p.hold) for h in hits), (sign, v)
    # The slowest plateau lies below Table I's v_s = 0.01 rad/s, the fastest 200 v_s above.
    assert speeds[0] < 0.01 / 4 and speeds[-1] >= 200 * 0.01
    # rest 0.5 + 28 plateaus x 1.03 + 12 fast holds x 0.33 + 0.03 + 2 slow cycles x 4 + 0.5
    assert ExcitationParams().duration == pytest.approx(41.83, abs=1e-9)
    assert COMPRESSED.duration < 17.0


@pytest.mark.parametrize(('model', 'preset', 'overrides'), [
    ('stribeck', 'validation', {}),
    ('lugre', 'simulation', {}),
    ('stribeck', 'validation', {'f_c': 0.25, 'f_s': 0.35, 'v_s': 0.03, 'f_m': 0.08}),
])
def test_every_plateau_runs_at_tau_ref_over_d_e_whatever_the_friction(model, preset, overrides):
    """Offline, the second half of every plateau moves at tau_ref / d_e within 0.5 %."""
    sc = protocol_scenario(COMPRESSED, rate_hz=1000.0)
    plant = dataclasses.replace(sc.plant,
                                friction=friction_from_preset(model, preset, **overrides))
    r = simulate(plant, sc.controllers[0].params, sc.reference)
    worst = 0.0
    for t0, t1, tau in _plateaus(COMPRESSED):
        if t1 - t0 < COMPRESSED.hold - 1e-9:
            continue  # the fast reversals' holds are transitions, not plateaus
        m = (r.t > 0.5 * (t0 + t1)) & (r.t < t1)
        worst = max(worst, abs(np.mean(r.theta_dot[m]) / (tau / COMPRESSED.d_e) - 1.0))
    assert worst < 5e-3
    assert np.max(np.abs(r.tau_m)) < 50.0  # never at the torque limit


@pytest.mark.parametrize(('fields', 'message'), [
    ({'v_min': 2.0, 'v_max': 1.0}, 'v_max'),
    ({'n_levels': 1}, 'n_levels'),
    ({'fast_cycles': -1}, 'fast_cycles'),
    ({'d_e': 0.0}, 'd_e'),
    ({'hold': float('nan')}, 'hold'),
])
def test_invalid_excitations_are_rejected_naming_the_field(fields, message):
    """Impossible settings raise ValueError naming the field."""
    with pytest.raises(ValueError, match=message):
        ExcitationParams(**fields)
