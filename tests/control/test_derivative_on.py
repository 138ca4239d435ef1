"""The PD derivative on the error or on the measurement: hand-computed steps and the switch."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mrfob_control.core.compensation import ControllerParams, ForceController
from mrfob_control.core.filters import lowpass_difference_step, N_FILTER_STATE
from mrfob_control.core.pd import N_PD_STATE, PDController, PDParams, pd_step
from mrfob_control.core.reference import evaluate
from mrfob_sim.core.plant import ActuatorSim, EnvironmentSim
from short_scenarios import compressed_fig7

T = 5e-4
P, D, OMEGA_D = 5.0, 0.1, 2 * math.pi * 100
A = math.exp(-OMEGA_D * T)


def _pd(form):
    return PDController(PDParams(P=P, D=D, omega_d=OMEGA_D, derivative_on=form))


def test_reference_step_gives_no_derivative_term_on_the_measurement():
    """Passes if, on a step's tick, u = tau_ref + P e + D d with d the filter step of -tau_e.

    The filter's step by hand: d[k] = a d[k-1] + (1 - a) (tau_e[k-1] - tau_e[k]) / T; the
    error form on the same inputs adds exactly its kick D (1 - a) delta(tau_ref) / T.
    """
    ticks = [(0.4, 0.35), (0.4, 0.37), (0.8, 0.38)]  # (tau_ref, tau_e); the step on tick 2
    meas, err = _pd('measurement'), _pd('error')
    u_meas = [meas.update(r, e, T) for r, e in ticks]
    u_err = [err.update(r, e, T) for r, e in ticks]
    d1 = (1 - A) * (0.35 - 0.37) / T
    d2 = A * d1 + (1 - A) * (0.37 - 0.38) / T
    assert u_meas[0] == 0.4 + P * (0.4 - 0.35)  # no derivative at start-up
    assert u_meas[1] == pytest.approx(0.4 + P * 0.03 + D * d1, rel=1e-12)
    assert u_meas[2] == pytest.approx(0.8 + P * (0.8 - 0.38) + D * d2, rel=1e-12)
    kick = D * (1 - A) * 0.4 / T
    assert kick == pytest.approx(21.57, abs=0.01)  # the Fig. 7 step at 2 kHz
    assert u_err[2] - u_meas[2] == pytest.approx(kick, rel=1e-9)
    assert u_err[1] == pytest.approx(u_meas[1], abs=1e-12)  # the same law off the step


def test_error_form_is_the_filtered_difference_of_the_error_to_the_bit():
    """Passes if u of the error form equals tau_ref + P e + D lowpass_difference_step(e) exactly.

    The filter of :mod:`filters` on e = tau_ref - tau_e, computed separately: the form the
    project ran before derivative_on existed, bit for bit.
    """
    rng = np.random.default_rng(3)
    refs = np.repeat(rng.choice([0.4, 0.8], size=20), 15)
    taus = rng.normal(0.6, 0.1, size=refs.size)
    pd = _pd('error')
    ctrl = ForceController(ControllerParams(compensation='none', pd=pd.params))
    st = np.zeros(N_FILTER_STATE)
    for r, e in zip(refs, taus, strict=True):
        d = lowpass_difference_step(st, 0, r - e, OMEGA_D, T)
        expected = r + P * (r - e) + D * d
        assert pd.update(r, e, T) == expected
        assert ctrl.update(r, e, 0.0, 0.0, T) == expected


def test_switch_keeps_the_filter_and_changes_nothing_until_the_reference_moves():
    """Passes if a run switched to measurement mid-kick equals the unswitched one to 1e-12.

    The switch comes 3 ticks after a reference step, while the kick decays; the runs part only
    at the next step (which the measurement form does not kick).
    """
    refs = np.r_[np.full(10, 0.4), np.full(40, 0.8), np.full(10, 0.4)]
    taus = 0.4 + 0.3 * (1 - np.exp(-np.arange(refs.size) / 8.0))
    plain = ForceController(ControllerParams(compensation='none'))
    switched = ForceController(ControllerParams(compensation='none'))
    a, b = [], []
    for k, (r, e) in enumerate(zip(refs, taus, strict=True)):
        if k == 13:
            switched.set_params(pd=dataclasses.replace(switched.params.pd,
                                                       derivative_on='measurement'))
        a.append(plain.update(r, e, 0.0, 0.0, T))
        b.append(switched.update(r, e, 0.0, 0.0, T))
    a, b = np.array(a), np.array(b)
    np.testing.assert_allclose(b[:50], a[:50], rtol=0, atol=1e-12)
    assert abs(a[12] - a[11]) > 1.0  # the kick was still decaying when it switched
    assert a[50] - b[50] == pytest.approx(-D * (1 - A) * 0.4 / T, rel=1e-6)  # no kick


def _closed_loop(spec, scenario, switch_at: int | None, to: str):
    """tau_m of the Fig. 7 plant with ForceController, derivative_on set to ``to`` at a tick."""
    plant = scenario.plant
    act = ActuatorSim(plant.actuator, plant.friction, coupling='split_extrapolate', h=plant.h)
    env = EnvironmentSim(plant.actuator.k, plant.environment, coupling='split_extrapolate',
                         h=plant.h)
    ctrl = ForceController(spec.params)
    n = round(1.2 / T)
    tau_m = np.empty(n)
    for k in range(n):
        if k == switch_at:
            ctrl.set_params(pd=dataclasses.replace(ctrl.params.pd, derivative_on=to))
        theta, theta_dot = act.x[0], act.x[1]
        tau_e = plant.actuator.k * (theta - env.x[2])
        tau_m[k] = ctrl.update(evaluate(scenario.reference, k * T), tau_e, theta, theta_dot, T)
        act.step(tau_m[k], env.x[2], env.x[3], T)
        env.step(theta, theta_dot, T)
    return tau_m


def _with_form(spec, form):
    return dataclasses.replace(spec, params=dataclasses.replace(
        spec.params, pd=dataclasses.replace(spec.params.pd, derivative_on=form)))


@pytest.mark.parametrize(('start', 'to'), [('error', 'measurement'),
                                            ('measurement', 'error')])
@pytest.mark.parametrize('after_step', [0, 1, 2, 5, 300])
def test_live_switch_moves_tau_m_by_no_more_than_a_normal_tick(start, to, after_step):
    """Passes if tau_m's change on the switch tick is no more than a tick's without a switch.

    MR-FOB f_r = f_m on the Fig. 7 plant (steps 0.4 N m), switched on the tick of the step at
    0.5 s, 1, 2, 5 ticks after it (a kick in flight) or on the plateau (300 ticks), either way.
    Off the step's tick the switched run equals the unswitched one there to 1e-9 N m (the
    filter keeps its state: a reset would drop or add up to the 21.6 N m kick); on the step's
    tick the change is that of a run in the new form throughout (switching to error there
    gives the error form's kick, as on any step).
    """
    sc = compressed_fig7(1.2, switch_at=0.6, frequency=1.0)
    spec = _with_form(sc.controllers[3], start)
    refs = evaluate(sc.reference, np.arange(round(1.2 / T)) * T)
    k_step = int(np.flatnonzero(np.diff(refs))[1]) + 1  # the step near 0.5 s
    assert abs(k_step * T - 0.5) <= 1.5 * T
    assert abs(refs[k_step] - refs[k_step - 1]) == pytest.approx(0.4)
    k = k_step + after_step
    base = _closed_loop(spec, sc, None, to)
    new = _closed_loop(_with_form(spec, to), sc, None, to)
    run = _closed_loop(spec, sc, k, to)
    np.testing.assert_array_equal(run[:k], base[:k])
    jump = abs(run[k] - run[k - 1])
    if after_step == 0:
        assert jump <= max(abs(base[k] - base[k - 1]), abs(new[k] - new[k - 1])) + 1e-6
        assert jump == pytest.approx(abs(new[k] - new[k - 1]), rel=1e-3)
    else:
        assert run[k] == pytest.approx(base[k], abs=1e-9)
        assert jump <= abs(base[k] - base[k - 1]) + 1e-9
    if after_step in (1, 2) and start == 'error':
        # A reset to the measurement form's filter value would drop the kick in flight.
        assert abs(base[k] - new[k]) > 2.0


def test_bad_derivative_on_is_refused_naming_the_field():
    """Passes if an unknown form raises ValueError naming derivative_on and the choices."""
    with pytest.raises(ValueError, match=r"derivative_on 'Measurement' is not one of error, "
                                         'measurement'):
        PDParams(derivative_on='Measurement')


def test_measurement_form_differences_tau_e_over_its_sample_interval():
    """Passes if, in real time, d = a d + (1 - a) (tau_e[k-1] - tau_e[k]) / dt_sample, a(dt).

    The filter runs on dt (the time since the last tick) and tau_e is differenced over
    dt_sample (between its measurements), as in the error form; tau_ref does not enter.
    """
    st = np.zeros(N_PD_STATE)
    pd_step(st, 0, P, D, OMEGA_D, True, 0.4, 0.30, T, T)
    dt, dt_sample = 3e-4, 1.5e-3
    u = pd_step(st, 0, P, D, OMEGA_D, True, 0.8, 0.33, dt, dt_sample)
    d = (1 - math.exp(-OMEGA_D * dt)) * (0.30 - 0.33) / dt_sample
    assert u == pytest.approx(0.8 + P * (0.8 - 0.33) + D * d, rel=1e-12)
    assert st[2] == pytest.approx(d, rel=1e-12)
