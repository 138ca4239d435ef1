"""RK4 plant integration: convergence order, energy conservation, sub-stepping."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_control.core.friction import CODE_NONE, N_PARAMS, ViscousFriction
from mrfob_sim.core.integrator import (
    COUPLING_MONOLITHIC,
    N_STATE,
    integrate_period,
    n_substeps,
    rk4_coupled,
)
from mrfob_sim.core.plant import Plant

J_M, K, J_E, D_E, K_E, F_M = 0.14, 58.0, 1.0, 2.0, 100.0, 0.05


def _linear_system():
    """State [theta, theta_dot, q, q_dot] of the viscous-friction plant: x' = A x + B tau_m."""
    a = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-K / J_M, -F_M / J_M, K / J_M, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [K / J_E, 0.0, -(K + K_E) / J_E, -D_E / J_E]])
    b = np.array([0.0, 1.0 / J_M, 0.0, 0.0])
    return a, b


def _exact(x0, tau, t_end):
    """Return the closed form through the augmented matrix exponential (input held)."""
    a, b = _linear_system()
    m = np.zeros((5, 5))
    m[:4, :4] = a
    m[:4, 4] = b * tau
    z = expm(m * t_end) @ np.concatenate([x0, [1.0]])
    return z[:4]


def _rk4(x0, tau, t_end, h):
    x = np.zeros(N_STATE)
    x[:4] = x0
    act = ActuatorParams(J_m=J_M, k=K).as_array()
    fr = ViscousFriction(f_m=F_M)
    for _ in range(round(t_end / h)):
        rk4_coupled(x, tau, act, fr.code, fr.as_array(), J_E, D_E, K_E, h)
    return x[:4]


def test_rk4_error_falls_16x_when_step_halves():
    """Passes if the global RK4 error against expm drops by 16 +- 2 when h is halved."""
    x0 = np.array([0.05, 0.0, -0.02, 0.3])
    exact = _exact(x0, 0.7, 1.0)
    e1 = np.max(np.abs(_rk4(x0, 0.7, 1.0, 4e-3) - exact))
    e2 = np.max(np.abs(_rk4(x0, 0.7, 1.0, 2e-3) - exact))
    assert e1 > 1e-9  # the error is well above round-off, so the ratio is meaningful
    assert 14.0 < e1 / e2 < 18.0


def test_rk4_matches_expm_at_default_step():
    """Passes if the default 1e-4 s step agrees with the matrix exponential to 1e-10 rad."""
    x0 = np.array([0.05, 0.0, -0.02, 0.3])
    assert np.max(np.abs(_rk4(x0, 0.7, 1.0, 1e-4) - _exact(x0, 0.7, 1.0))) < 1e-10


def test_frictionless_spring_mass_keeps_its_energy():
    """Passes if total energy of the undamped, uncontrolled plant drifts by < 1e-9 relative."""
    x = np.zeros(N_STATE)
    x[0], x[3] = 0.1, -0.5
    act = ActuatorParams(J_m=J_M, k=K).as_array()

    def energy(s):
        return 0.5 * (J_M * s[1] ** 2 + K * (s[0] - s[2]) ** 2 + J_E * s[3] ** 2
                      + K_E * s[2] ** 2)

    e0 = energy(x)
    for _ in range(100):  # 100 periods of 0.1 s = 10 s
        integrate_period(x, 0.0, act, CODE_NONE, np.zeros(N_PARAMS), J_E, 0.0, K_E, 1e-4, 1000,
                         COUPLING_MONOLITHIC)
    assert abs(energy(x) - e0) / e0 < 1e-9
    assert abs(x[0]) > 1e-3  # it really moved


def test_substeps_under_slower_controller_equal_single_steps():
    """Passes if one Plant.step of 5e-4 s equals five RK4 steps of 1e-4 s with tau_m held."""
    env = EnvironmentSchedule.constant(EnvironmentParams(J_e=J_E, k_e=K_E, d_e=D_E))
    plant = Plant(ActuatorParams(J_m=J_M, k=K), ViscousFriction(f_m=F_M), env)
    plant.step(0.4, 5e-4)
    x = np.zeros(N_STATE)
    act = ActuatorParams(J_m=J_M, k=K).as_array()
    fr = ViscousFriction(f_m=F_M)
    for _ in range(5):
        rk4_coupled(x, 0.4, act, fr.code, fr.as_array(), J_E, D_E, K_E, 1e-4)
    np.testing.assert_array_equal(plant.x, x)


def test_plant_clamps_tau_m_to_the_torque_limit():
    """Passes if a 10 N m command under a 1 N m limit moves the plant as 1 N m does."""
    env = EnvironmentSchedule.constant(EnvironmentParams(J_e=J_E, k_e=K_E, d_e=D_E))
    limited = Plant(ActuatorParams(J_m=J_M, k=K, tau_max=1.0), None, env)
    ref = Plant(ActuatorParams(J_m=J_M, k=K), None, env)
    for _ in range(20):
        limited.step(10.0, 5e-4)
        ref.step(1.0, 5e-4)
    np.testing.assert_array_equal(limited.x, ref.x)


@pytest.mark.parametrize(('period', 'h'), [(5e-4, 3e-4), (0.0, 1e-4), (1e-4, -1.0)])
def test_controller_period_must_be_a_multiple_of_the_step(period, h):
    """Passes if a period that is not a positive integer multiple of h is rejected."""
    with pytest.raises(ValueError, match='s'):
        n_substeps(period, h)


def test_n_substeps_counts():
    """Passes if 2 kHz over 1e-4 s RK4 gives 5 sub-steps."""
    assert n_substeps(5e-4, 1e-4) == 5
