"""N joints in one kernel call: each joint equals its own single-joint controller, exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_control.core.compensation import ControllerParams, ForceController
from mrfob_control.core.joints import JointControllers

T = 5e-4


def _params():
    return [ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.26, omega_q=125.7,
                             tau_max=5.0),
            ControllerParams(compensation='model'),
            ControllerParams(compensation='dob', J_r=0.14, omega_q=300.0),
            ControllerParams(compensation='none', velocity='estimated')]


def test_each_joint_equals_its_single_joint_controller_bit_for_bit():
    """400 ticks of random inputs, a retune and an invalid tick: joint i == ForceController i."""
    rng = np.random.default_rng(11)
    params = _params()
    joints = JointControllers(params)
    singles = [ForceController(p) for p in params]
    n = len(params)
    for k in range(400):
        tau_ref, tau_e, theta, theta_dot = rng.normal(size=(4, n))
        dt = T * (1 + (k % 3))
        valid = np.ones(n, dtype=bool)
        if k == 200:
            valid[1] = False
        if k == 300:
            new = ControllerParams(compensation='mrfob', J_r=0.2, f_r=0.0, omega_q=200.0,
                                   tau_max=5.0)
            joints.set_params(0, new)
            singles[0].set_params(new)
        applied = rng.normal(size=n)
        use = rng.random(n) < 0.1
        got = joints.update(tau_ref, tau_e, theta, theta_dot, dt, applied, use, valid).copy()
        for i, c in enumerate(singles):
            if not valid[i]:
                c.hold()
                assert got[i] == 0.0
                continue
            want = c.update(tau_ref[i], tau_e[i], theta[i],
                            None if params[i].velocity == 'estimated' else theta_dot[i], dt,
                            tau_applied=applied[i] if use[i] else None)
            assert got[i] == want, (k, i)
            assert joints.tau_frc_hat[i] == c.tau_frc_hat
            assert joints.u[i] == c.u


def test_rate_limit_bounds_each_change_of_the_command():
    """tau_rate_max = 100 N m/s at 2 kHz: the command moves by <= 0.05 N m a tick, up to u."""
    p = ControllerParams(compensation='none', tau_rate_max=100.0)
    c = ForceController(p)
    taus = [c.update(1.0, 0.0, 0.0, 0.0, T) for _ in range(200)]
    steps = np.diff([0.0, *taus])
    assert np.max(np.abs(steps)) == pytest.approx(0.05, rel=1e-12)
    assert taus[0] == pytest.approx(0.05) and taus[-1] == pytest.approx(6.0)  # u = 1 + 5 * 1
    unlimited = ForceController(ControllerParams(compensation='none'))
    assert unlimited.update(1.0, 0.0, 0.0, 0.0, T) == pytest.approx(6.0)
    with pytest.raises(ValueError, match='tau_rate_max'):
        ControllerParams(tau_rate_max=0.0)
    assert math.isinf(ControllerParams().tau_rate_max)
