"""MR-FOB and DOB: discrete contract, frequency response of eq. (2), bumpless change, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_control.core.compensation import ControllerParams, ForceController
from mrfob_control.core.observer import (
    DOB,
    MRFOB,
    DOBParams,
    MRFOBParams,
    N_OBSERVER_STATE,
    observer_advance,
    observer_commit,
    observer_output,
)

T = 5e-4


def _contract_loop(u, tau_e, v, J_r, f_r, omega_q, tau_max=math.inf):
    """Hand-written contract recurrence (independent of the kernels)."""
    a = math.exp(-omega_q * T)
    z, out_m, out_hat = 0.0, [], []
    for uk, ek, vk in zip(u, tau_e, v, strict=True):
        hat = z - J_r * omega_q * vk
        tm = min(max(uk + hat, -tau_max), tau_max)
        z = a * z + (1 - a) * ((tm - ek) + (J_r * omega_q - f_r) * vk)
        out_m.append(tm)
        out_hat.append(hat)
    return np.array(out_m), np.array(out_hat)


def test_mrfob_follows_the_discrete_contract():
    """Passes if MRFOB.update reproduces the contract recurrence to 1e-12, clamp included."""
    rng = np.random.default_rng(3)
    u, tau_e, v = rng.normal(size=(3, 400))
    obs = MRFOB(MRFOBParams(J_r=0.154, f_r=0.2, omega_q=2 * math.pi * 20))
    got = np.array([obs.update(a, b, c, T, tau_max=3.0) for a, b, c in zip(u, tau_e, v,
                                                                            strict=True)])
    exp_m, _ = _contract_loop(u, tau_e, v, 0.154, 0.2, 2 * math.pi * 20, tau_max=3.0)
    np.testing.assert_allclose(got, exp_m, rtol=0, atol=1e-12)
    assert np.max(np.abs(got)) == 3.0  # the clamp was active (anti-windup path exercised)


def test_dob_is_the_mrfob_filter_without_tau_e_and_f_r():
    """Passes if the DOB equals the contract recurrence with tau_e = 0, f_r = 0, J_r = J_n."""
    rng = np.random.default_rng(4)
    u, v = rng.normal(size=(2, 300))
    dob = DOB(DOBParams(J_n=0.14, omega_q=100.0))
    got = np.array([dob.update(a, c, T) for a, c in zip(u, v, strict=True)])
    exp_m, _ = _contract_loop(u, np.zeros_like(u), v, 0.14, 0.0, 100.0)
    np.testing.assert_allclose(got, exp_m, rtol=0, atol=1e-12)


def test_estimate_matches_eq2_frequency_response():
    """Passes if a sinusoidal theta_dot gives the closed-form response of the discrete filter.

    With tau_m = tau_e = 0 at the input (u cancels the estimate), the steady-state phasor of
    tau_frc_hat equals H_d = (1 - a) c / (e^{jwT} - a) - J_r omega_q, c = J_r omega_q - f_r,
    within 1e-3 relative, and the continuous -(J_r s + f_r) Q(s) of eq. (2) within the
    ZOH half-sample term J_r omega_q omega T (absolute).
    """
    J_r, f_r, wq, w, dt = 0.154, 0.3, 2 * math.pi * 100, 2 * math.pi * 5, 1e-4
    st = np.zeros(N_OBSERVER_STATE)
    t = np.arange(int(2.0 / dt)) * dt
    hat = []
    for tk in t:
        v = math.sin(w * tk)
        # feed tau_m - tau_e = 0: the kernels' tick with tau_e set to the tau_m it outputs
        observer_advance(st, 0, dt, 0.0, False)
        h = observer_output(st, 0, J_r, wq, v)
        observer_commit(st, 0, J_r, f_r, wq, h, h, v)
        hat.append(h)
    hat = np.array(hat)[t > 1.0]
    tt = t[t > 1.0]
    a = math.exp(-wq * dt)
    h_disc = (1 - a) * (J_r * wq - f_r) / (np.exp(1j * w * dt) - a) - J_r * wq
    h_cont = -(J_r * 1j * w + f_r) * wq / (1j * w + wq)
    # phasor of the steady-state response to sin(w t) = Im(e^{jwt}): 2 mean(y e^{-jwt}) = H / j
    phasor = 2.0 * np.mean(hat * np.exp(-1j * w * tt)) * 1j
    assert abs(phasor - h_disc) / abs(h_disc) < 1e-3
    assert abs(phasor - h_cont) < J_r * wq * w * dt


def test_bumpless_parameter_change():
    """Passes if changing J_r, f_r, omega_q moves tau_m by < 1 % of the naive jump."""
    p0 = ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.0, omega_q=2 * math.pi * 20)
    a, b = ForceController(p0), ForceController(p0)
    v = 0.8
    for k in range(200):
        for c in (a, b):
            c.update(0.6, 0.5 + 1e-3 * k, 0.01 * k, v, T)
    b.set_params(J_r=0.2, f_r=0.26, omega_q=2 * math.pi * 50)
    ta = a.update(0.6, 0.7, 2.0, v, T)
    tb = b.update(0.6, 0.7, 2.0, v, T)
    naive = abs(0.2 * 2 * math.pi * 50 - 0.154 * 2 * math.pi * 20) * v  # z kept, output jumps
    assert naive > 20.0
    assert abs(tb - ta) < 0.01 * naive
    assert abs(tb - ta) < 1e-9  # same velocity as the last step: the output is unchanged


def test_switching_the_observer_in_starts_at_zero_estimate():
    """Passes if switching from PD to MR-FOB at speed gives tau_frc_hat = 0 on the next step."""
    c = ForceController(ControllerParams(compensation='none'))
    for _ in range(10):
        c.update(0.6, 0.5, 0.1, 1.5, T)
    c.set_params(compensation='mrfob')
    c.update(0.6, 0.5, 0.1, 1.5, T)
    assert abs(c.tau_frc_hat) < 1e-12


def test_reset_returns_to_initial_state():
    """Passes if after reset() the observer output equals that of a fresh observer."""
    obs, fresh = MRFOB(), MRFOB()
    for k in range(50):
        obs.update(0.3, 0.1, 0.01 * k, T)
    obs.reset()
    assert obs.update(0.2, 0.1, 0.5, T) == fresh.update(0.2, 0.1, 0.5, T)


@pytest.mark.parametrize(('kwargs', 'name'), [
    ({'J_r': 0.0}, 'J_r'),
    ({'J_r': float('nan')}, 'J_r'),
    ({'f_r': -0.1}, 'f_r'),
    ({'omega_q': float('inf')}, 'omega_q'),
    ({'omega_q': 0.0}, 'omega_q'),
])
def test_invalid_observer_parameters_are_rejected(kwargs, name):
    """Passes if each invalid MR-FOB parameter raises ValueError naming it."""
    with pytest.raises(ValueError, match=name):
        MRFOBParams(**kwargs)


def test_invalid_dob_and_bumpless_change_validate():
    """Passes if DOBParams and set_params reject invalid values before applying them."""
    with pytest.raises(ValueError, match='J_n'):
        DOBParams(J_n=-1.0)
    obs = MRFOB()
    with pytest.raises(ValueError, match='J_r'):
        obs.set_params(J_r=-1.0)
    assert obs.params.J_r == pytest.approx(0.154)
