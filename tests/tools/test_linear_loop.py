"""The linearised force loop against the offline runner, python-control and closed forms."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

from mrfob_control.core.friction import friction_from_preset
from mrfob_sim.core.environment import EnvironmentSchedule
from mrfob_tools import metrics as m
from mrfob_tools.linear_loop import closed_loop, dominant_poles, overshoot_pct, \
    second_order_zeta
from mrfob_tools.offline.runner import simulate
from mrfob_tools.offline.scenario import load_scenario

SC = load_scenario('fig7')
SOFT, STIFF = SC.plant.environment.params


def _params(index: int, form: str):
    p = SC.controllers[index].params
    return dataclasses.replace(p, pd=dataclasses.replace(p.pd, derivative_on=form))


def _loop(params, env):
    return closed_loop(0.14, 58.0, 0.26, env.J_e, env.damping, env.k_e, params)


@pytest.mark.parametrize('form', ['error', 'measurement'])
@pytest.mark.parametrize('env', [SOFT, STIFF], ids=['soft', 'stiff'])
@pytest.mark.parametrize('index', [0, 2, 3], ids=['PD', 'f_r=0', 'f_r=f_m'])
def test_linear_loop_is_the_offline_runner_with_viscous_friction(index, env, form):
    """Passes if a 0.4 N m step from rest agrees with the offline runner to 8 mN m.

    The runner at 2 kHz with RK4, the observer's one-tick delay and the plant's viscous
    friction only (f_m = 0.26 N m s/rad), against the continuous linear loop; the overshoots
    agree to 1 percentage point.
    """
    params = _params(index, form)
    plant = dataclasses.replace(SC.plant, friction=friction_from_preset('viscous', 'validation'),
                                environment=EnvironmentSchedule((0.0,), (env,)), duration=2.0)
    tau_ref = np.full(plant.n_ticks, 0.4)
    tau_ref[0] = 0.0
    r = simulate(plant, params, tau_ref)
    t = r.t[1:] - r.t[1]
    sys = _loop(params, env)
    y = 0.4 * np.asarray(control.forced_response(sys, t, np.ones_like(t)).outputs).ravel()
    assert np.max(np.abs(r.tau_e[1:] - y)) <= 0.008
    sim = m.overshoot(r.t[1:], tau_ref[1:], r.tau_e[1:])[0]
    assert sim == pytest.approx(overshoot_pct(sys), abs=1.0)


def test_the_derivative_form_moves_zeros_not_poles():
    """Passes if both forms' loops have the same poles (1e-9 relative), different responses."""
    for index in range(4):
        for env in (SOFT, STIFF):
            a, b = (_loop(_params(index, f), env) for f in ('error', 'measurement'))
            pa, pb = np.sort_complex(a.poles()), np.sort_complex(b.poles())
            np.testing.assert_allclose(pa, pb, rtol=1e-9)
            assert control.dcgain(a) == pytest.approx(1.0, abs=1e-9)  # no static error
    stiff = [overshoot_pct(_loop(_params(3, f), STIFF)) for f in ('error', 'measurement')]
    assert stiff[0] > stiff[1] + 10.0  # the error form's zero adds overshoot


@pytest.mark.parametrize('index', range(4))
def test_overshoot_equals_python_controls_step_info(index):
    """Passes if the modal overshoot equals control.step_info's to 0.01 percentage points."""
    for env in (SOFT, STIFF):
        sys = _loop(_params(index, 'error'), env)
        assert overshoot_pct(sys) == pytest.approx(control.step_info(sys)['Overshoot'],
                                                   abs=0.01)


def test_dominant_mode_of_a_second_order_pair_and_of_a_hidden_one():
    """Passes if a pole pair gives its zeta and omega_n back, and a hidden one is passed over.

    omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2) exactly; a lightly damped pair that the
    output barely shows is not taken for the dominant one.
    """
    wn, zeta = 12.0, 0.3
    pair = control.ss(control.tf([wn ** 2], [1.0, 2 * zeta * wn, wn ** 2]))
    mode = dominant_poles(pair)
    assert mode.zeta == pytest.approx(zeta, rel=1e-9)
    assert mode.omega_n == pytest.approx(wn, rel=1e-9)
    assert overshoot_pct(pair) == pytest.approx(100 * math.exp(-math.pi * zeta
                                                               / math.sqrt(1 - zeta ** 2)),
                                                abs=1e-3)
    assert second_order_zeta(overshoot_pct(pair)) == pytest.approx(zeta, abs=1e-5)
    hidden = control.ss(control.tf([1e-3 * 270.0 ** 2], [1.0, 2 * 0.1 * 270.0, 270.0 ** 2]))
    both = control.parallel(pair, hidden)
    assert dominant_poles(both).omega_n == pytest.approx(wn, rel=1e-9)
    soft = dominant_poles(_loop(_params(3, 'error'), SOFT))
    assert soft.omega_n < 20.0  # not the 270 rad/s motor-against-J_e pair
    real = control.ss(control.tf([4.0], [1.0, 5.0, 4.0]))  # poles -1, -4
    assert dominant_poles(real).zeta == 1.0 and overshoot_pct(real) == 0.0


def test_unstable_loop_has_no_overshoot():
    """Passes if a loop with a right-half-plane pole is refused with a ValueError."""
    with pytest.raises(ValueError, match='unstable'):
        overshoot_pct(control.ss(control.tf([1.0], [1.0, -1.0])))
