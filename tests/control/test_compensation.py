"""ForceController: the named compensations equal their building blocks, step by step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_control.core.compensation import ControllerParams, ForceController
from mrfob_control.core.observer import DOB, MRFOB, DOBParams, MRFOBParams
from mrfob_control.core.pd import PDController
from mrfob_control.core.velocity import VelocityEstimator
from mrfob_control.core.friction import friction_from_preset

T = 5e-4
RNG = np.random.default_rng(7)
TAU_REF, TAU_E, THETA_DOT = RNG.normal(0.6, 0.2, size=(3, 300))
THETA = np.cumsum(THETA_DOT) * T


@pytest.mark.parametrize('comp', ['none', 'model', 'mrfob', 'dob'])
def test_compensation_equals_pd_plus_its_estimate(comp):
    """Passes if tau_m equals PD u plus the separately computed estimate to 1e-12 N m."""
    params = ControllerParams(compensation=comp, J_r=0.154, f_r=0.1, omega_q=2 * math.pi * 20)
    ctrl = ForceController(params)
    pd = PDController(params.pd)
    mrfob = MRFOB(MRFOBParams(J_r=0.154, f_r=0.1, omega_q=2 * math.pi * 20))
    dob = DOB(DOBParams(J_n=0.154, omega_q=2 * math.pi * 20))
    model = friction_from_preset('stribeck', 'validation')
    for r, e, th, v in zip(TAU_REF, TAU_E, THETA, THETA_DOT, strict=True):
        got = ctrl.update(r, e, th, v, T)
        u = pd.update(r, e, T)
        if comp == 'none':
            exp = u
        elif comp == 'model':
            exp = u + model.model_torque(v)
        elif comp == 'mrfob':
            exp = mrfob.update(u, e, v, T)
        else:
            exp = dob.update(u, v, T)
        assert got == pytest.approx(exp, abs=1e-12)
        assert ctrl.u == pytest.approx(u, abs=1e-12)


def test_missing_velocity_is_estimated_from_theta():
    """Passes if theta_dot=None uses the encoder estimator's value, step by step."""
    ctrl = ForceController(ControllerParams(compensation='mrfob'))
    est = VelocityEstimator(ctrl.params.velocity_params)
    for r, e, th in zip(TAU_REF, TAU_E, THETA, strict=True):
        ctrl.update(r, e, th, None, T)
        assert ctrl.theta_dot == est.update(th, T)


def test_estimated_velocity_source_ignores_the_given_value():
    """Passes if velocity='estimated' differentiates theta even when theta_dot is passed."""
    a = ForceController(ControllerParams(velocity='estimated'))
    b = ForceController(ControllerParams())
    for r, e, th in zip(TAU_REF, TAU_E, THETA, strict=True):
        assert a.update(r, e, th, 123.0, T) == b.update(r, e, th, None, T)


@pytest.mark.parametrize(('kwargs', 'name'), [
    ({'compensation': 'pid'}, 'compensation'),
    ({'velocity': 'measured'}, 'velocity'),
    ({'J_r': 0.0}, 'J_r'),
    ({'tau_max': -1.0}, 'tau_max'),
    ({'pd': {'P': 5.0}}, 'pd'),
])
def test_invalid_controller_parameters(kwargs, name):
    """Passes if invalid names and values raise ValueError naming the field."""
    with pytest.raises(ValueError, match=name):
        ControllerParams(**kwargs)


def test_update_rejects_non_positive_dt():
    """Passes if dt <= 0 raises ValueError."""
    with pytest.raises(ValueError, match='dt'):
        ForceController().update(0.6, 0.0, 0.0, 0.0, 0.0)
