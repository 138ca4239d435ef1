"""Environment parameters, damping ratio and schedules."""

from __future__ import annotations

import math

import pytest

from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule


def test_damping_from_ratio():
    """Passes if zeta = 1 gives d_e = 2 sqrt(k_e J_e) (critically damped)."""
    p = EnvironmentParams(J_e=0.001, k_e=5.0, zeta=1.0)
    assert p.damping == pytest.approx(2.0 * math.sqrt(0.005), rel=1e-15)
    assert EnvironmentParams(J_e=1.0, k_e=100.0, d_e=3.0).damping == 3.0
    assert EnvironmentParams(J_e=1.0, k_e=100.0).damping == 0.0


def test_schedule_switches_at_given_times():
    """Passes if the schedule returns the soft environment before 15 s and stiff after."""
    s = EnvironmentSchedule.from_list([{'t': 0.0, 'J_e': 0.001, 'k_e': 5.0, 'zeta': 1.0},
                                       {'t': 15.0, 'J_e': 1.0, 'k_e': 100.0, 'zeta': 1.0}])
    assert s.at(14.999).k_e == 5.0
    assert s.at(15.0).k_e == 100.0
    t, p = s.as_arrays()
    assert t.tolist() == [0.0, 15.0] and p.shape == (2, 3)
    assert p[1, 1] == pytest.approx(20.0)


@pytest.mark.parametrize(('kwargs', 'name'), [
    ({'J_e': 0.0, 'k_e': 1.0}, 'J_e'),
    ({'J_e': 1.0, 'k_e': -1.0}, 'k_e'),
    ({'J_e': 1.0, 'k_e': 1.0, 'd_e': 1.0, 'zeta': 1.0}, 'not both'),
    ({'J_e': 1.0, 'k_e': 1.0, 'zeta': float('nan')}, 'zeta'),
])
def test_invalid_environment_is_rejected(kwargs, name):
    """Passes if invalid environment parameters raise ValueError naming the rule."""
    with pytest.raises(ValueError, match=name):
        EnvironmentParams(**kwargs)


def test_invalid_schedule_and_actuator_are_rejected():
    """Passes if unordered switch times, a late start and bad actuator values are rejected."""
    p = EnvironmentParams(J_e=1.0, k_e=1.0)
    with pytest.raises(ValueError, match='increase'):
        EnvironmentSchedule((0.0, 2.0, 1.0), (p, p, p))
    with pytest.raises(ValueError, match='t = 0'):
        EnvironmentSchedule((1.0,), (p,))
    with pytest.raises(ValueError, match='unknown'):
        EnvironmentSchedule.from_list([{'t': 0.0, 'J_e': 1.0, 'k_e': 1.0, 'm': 2.0}])
    with pytest.raises(ValueError, match='J_m'):
        ActuatorParams(J_m=-0.1)
    with pytest.raises(ValueError, match='tau_max'):
        ActuatorParams(tau_max=0.0)
