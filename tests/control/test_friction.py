"""Friction models: eq. (21) point-wise, stick handling, LuGre steady state, presets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_control.core.friction import (
    TABLE_I,
    CoulombFriction,
    LuGreFriction,
    NoFriction,
    StribeckFriction,
    ViscousFriction,
    friction_from_preset,
    static_friction_model,
)
from mrfob_sim.core.plant import Plant

VAL = TABLE_I['validation']


def _eq21(v, f_c, f_s, v_s, f_m):
    return (f_c + (f_s - f_c) * np.exp(-(v / v_s) ** 2)) * np.sign(v) + f_m * v


def test_eq21_point_wise_with_ideal_sign():
    """Passes if v_eps = 0 reproduces eq. (21) exactly at chosen velocities, including v = 0."""
    fr = StribeckFriction(f_c=VAL['f_c'], f_s=VAL['f_s'], v_s=VAL['v_s'], f_m=VAL['f_m'],
                          v_eps=0.0)
    v = np.array([-2.0, -0.05, -0.01, -1e-4, 0.0, 1e-4, 0.003, 0.01, 0.2, 5.0])
    expected = _eq21(v, VAL['f_c'], VAL['f_s'], VAL['v_s'], VAL['f_m'])
    np.testing.assert_allclose(fr.torque(v), expected, rtol=1e-14, atol=1e-15)
    # hand value: v = v_s -> g = f_c + (f_s - f_c)/e
    assert fr.torque(0.01) == pytest.approx(0.401 + 0.038 / math.e + 0.26 * 0.01, rel=1e-14)


def test_regularised_model_equals_eq21_outside_the_band():
    """Passes if simulator and compensator equal eq. (21) for |v| >= v_eps, any applied torque."""
    fr = friction_from_preset('stribeck', 'validation')
    v = np.concatenate([-np.logspace(-3, 1, 20), np.logspace(-3, 1, 20)])
    expected = _eq21(v, VAL['f_c'], VAL['f_s'], VAL['v_s'], VAL['f_m'])
    np.testing.assert_allclose(fr.torque(v, tau_app=0.37), expected, rtol=1e-13)
    np.testing.assert_allclose(fr.model_torque(v), expected, rtol=1e-13)


def test_stick_term_balances_applied_torque_at_rest():
    """Passes if at v = 0 friction equals the applied torque below f_s and f_s above it."""
    fr = friction_from_preset('stribeck', 'validation')
    assert fr.torque(0.0, tau_app=0.3) == pytest.approx(0.3, abs=1e-15)
    assert fr.torque(0.0, tau_app=-0.42) == pytest.approx(-0.42, abs=1e-15)
    assert fr.torque(0.0, tau_app=1.0) == pytest.approx(VAL['f_s'], abs=1e-15)
    assert fr.model_torque(0.0) == 0.0


def test_static_model_is_continuous_at_the_band_edge():
    """Passes if the simulated friction changes by < 1e-9 N m across |v| = v_eps."""
    fr = friction_from_preset('stribeck', 'validation')
    for tau_app in (-1.0, 0.0, 0.2, 1.0):
        lo = fr.torque(fr.v_eps * (1 - 1e-10), tau_app=tau_app)
        hi = fr.torque(fr.v_eps * (1 + 1e-10), tau_app=tau_app)
        assert abs(hi - lo) < 1e-9


def _plant(tau_m, seconds):
    env = EnvironmentSchedule.constant(EnvironmentParams(J_e=0.001, k_e=5.0, zeta=1.0))
    plant = Plant(ActuatorParams(), friction_from_preset('stribeck', 'validation'), env)
    for _ in range(round(seconds / 5e-4)):
        plant.step(tau_m, 5e-4)
    return plant


def test_motor_sticks_below_stiction_without_drift():
    """Passes if a 0.3 N m load (< f_s) leaves the motor exactly at rest for 2 s."""
    plant = _plant(0.3, 2.0)
    assert plant.x[0] == 0.0 and plant.x[1] == 0.0


def test_motor_breaks_away_above_stiction_and_then_sticks_at_spring_balance():
    """Passes if 0.6 N m (> f_s) moves the motor and it then stops with |tau_m - tau_e| <= f_s."""
    plant = _plant(0.6, 3.0)
    assert plant.x[0] > 1e-3
    assert abs(plant.x[1]) < 1e-6
    assert abs(0.6 - plant.tau_e) <= VAL['f_s'] + 1e-9


def test_lugre_steady_sliding_equals_eq21():
    """Passes if at z = g(v) sgn(v) / sigma_0 LuGre gives z_dot = 0 and the eq. (21) torque."""
    fr = friction_from_preset('lugre', 'simulation')
    s = TABLE_I['simulation']
    for v in (-0.3, -0.05, 0.02, 0.1, 1.0):
        g = s['f_c'] + (s['f_s'] - s['f_c']) * math.exp(-(v / s['v_s']) ** 2)
        z = g * math.copysign(1.0, v) / s['sigma_0']
        assert fr.state_derivative(v, z) == pytest.approx(0.0, abs=1e-14)
        assert fr.torque(v, z=z) == pytest.approx(_eq21(v, s['f_c'], s['f_s'], s['v_s'],
                                                        s['f_m']), rel=1e-12)


def test_lugre_pre_sliding_is_a_spring():
    """Passes if at v = 0 LuGre torque is sigma_0 z (bristle spring) and z does not move."""
    fr = LuGreFriction()
    assert fr.torque(0.0, z=1e-3) == pytest.approx(0.26, rel=1e-12)
    assert fr.state_derivative(0.0, 1e-3) == 0.0


def test_viscous_and_coulomb():
    """Passes if viscous is f_m v and Coulomb is f_c sgn(v) outside the band."""
    assert ViscousFriction(0.2).torque(3.0) == pytest.approx(0.6)
    c = CoulombFriction(0.4)
    np.testing.assert_allclose(c.torque(np.array([-1.0, 0.5])), [-0.4, 0.4])
    assert static_friction_model(0.5e-3, 0.0, 0.4, 0.4, 1.0, 1e-3) == pytest.approx(0.2)


def test_presets_carry_table_i():
    """Passes if presets equal the Table I columns."""
    lug = friction_from_preset('lugre', 'simulation')
    assert (lug.sigma_0, lug.sigma_1, lug.f_m, lug.f_s, lug.f_c, lug.v_s) == (
        260.0, 0.6, 0.01, 0.5, 0.4, 0.1)
    st = friction_from_preset('stribeck', 'validation')
    assert (st.f_m, st.f_s, st.f_c, st.v_s) == (0.26, 0.439, 0.401, 0.01)
    assert TABLE_I['simulation']['omega_q'] == pytest.approx(2 * math.pi * 100)


@pytest.mark.parametrize(('factory', 'name'), [
    (lambda: StribeckFriction(f_c=-0.1), 'f_c'),
    (lambda: StribeckFriction(v_s=0.0), 'v_s'),
    (lambda: StribeckFriction(f_m=float('nan')), 'f_m'),
    (lambda: LuGreFriction(sigma_0=float('inf')), 'sigma_0'),
    (lambda: ViscousFriction(f_m=-1.0), 'f_m'),
    (lambda: friction_from_preset('lugre', 'validation'), 'sigma_0'),
    (lambda: friction_from_preset('stribeck', 'nope'), 'preset'),
    (lambda: friction_from_preset('dahl'), 'dahl'),
])
def test_invalid_friction_parameters_are_rejected(factory, name):
    """Passes if each invalid parameter raises ValueError naming it."""
    with pytest.raises(ValueError, match=name):
        factory()


@pytest.mark.parametrize('model', [NoFriction(), ViscousFriction(), CoulombFriction(),
                                   StribeckFriction(), LuGreFriction()],
                         ids=lambda m: type(m).__name__)
def test_scalar_torque_equals_the_array_path_bit_for_bit(model):
    """The scalar fast path (ground truth every period) is the array path's kernel: same bits."""
    rng = np.random.default_rng(7)
    v = np.concatenate([rng.normal(0.0, 0.05, 500), [0.0, -0.0, 1e-12, -1e-12]])
    z = np.concatenate([rng.normal(0.0, 1e-3, 500), np.zeros(4)])
    tau_app = np.concatenate([rng.normal(0.0, 1.0, 500), [0.3, -0.3, 0.0, 2.0]])
    array = model.torque(v, z, tau_app)
    scalar = [model.torque(float(a), float(b), float(c))
              for a, b, c in zip(v, z, tau_app, strict=True)]
    assert all(isinstance(s, float) for s in scalar)
    np.testing.assert_array_equal(np.array(scalar), array)
    assert model.torque(np.float64(v[0]), 0.0, 0.0) == model.torque(v[:1])[0]  # numpy scalar
