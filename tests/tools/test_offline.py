"""Offline runner: node-path equivalence, couplings, batch, delay, no-friction estimate."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from mrfob_control.core.compensation import ControllerParams, ForceController
from mrfob_control.core.reference import ReferenceProfile, evaluate
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_control.core.friction import NoFriction, friction_from_preset
from mrfob_sim.core.plant import ActuatorSim, EnvironmentSim, Plant
from mrfob_tools import metrics as m
from mrfob_tools.offline.runner import PlantSetup, simulate, simulate_batch
from mrfob_tools.offline.scenario import load_scenario, scenario_dir, with_derivative_on

SQUARE = ReferenceProfile(kind='square', offset=0.6, amplitude=0.2, frequency=0.2)
ENV7 = EnvironmentSchedule.from_list([{'t': 0.0, 'J_e': 0.001, 'k_e': 5.0, 'zeta': 1.0},
                                      {'t': 1.0, 'J_e': 1.0, 'k_e': 100.0, 'zeta': 1.0}])
T = 5e-4


def _plant(coupling='monolithic', duration=2.0, **kw):
    return PlantSetup(ActuatorParams(), friction_from_preset('stribeck', 'validation'), ENV7,
                      duration, T, coupling=coupling, **kw)


CTRL = ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.26, omega_q=2 * math.pi * 20)


def test_lockstep_split_objects_reproduce_the_offline_split_coupling():
    """Passes if ForceController + ActuatorSim + EnvironmentSim match split_hold to 1e-9 N m."""
    res = simulate(_plant('split_hold'), CTRL, SQUARE)
    ctrl = ForceController(CTRL)
    act = ActuatorSim(ActuatorParams(), friction_from_preset('stribeck', 'validation'),
                      'split_hold')
    env = EnvironmentSim(58.0, ENV7, 'split_hold')
    tau_e = []
    for k, t in enumerate(res.t):
        th, thd, q, qd = act.x[0], act.x[1], env.x[2], env.x[3]
        tau_e.append(58.0 * (th - q))
        tau_m = ctrl.update(evaluate(SQUARE, k * T), tau_e[-1], th, thd, T)
        act.step(tau_m, q, qd, T)
        env.step(th, thd, T)
        assert t == pytest.approx(k * T)
    assert np.max(np.abs(np.array(tau_e) - res.tau_e)) < 1e-9


def test_lockstep_plant_object_reproduces_the_monolithic_run():
    """Passes if ForceController + Plant one step at a time match the jitted loop to 1e-9."""
    res = simulate(_plant(), CTRL, SQUARE)
    ctrl = ForceController(CTRL)
    plant = Plant(ActuatorParams(), friction_from_preset('stribeck', 'validation'), ENV7)
    err = 0.0
    for k in range(res.t.size):
        err = max(err, abs(plant.tau_e - res.tau_e[k]))
        plant.step(ctrl.update(evaluate(SQUARE, k * T), plant.tau_e, plant.x[0], plant.x[1],
                               T), T)
    assert err < 1e-9


def test_extrapolating_split_is_closest_to_monolithic():
    """Passes if split_extrapolate is within 1e-4 N m RMS of monolithic and beats the others."""
    mono = simulate(_plant(duration=4.0), CTRL, SQUARE)
    err = {c: m.rmse(simulate(_plant(c, duration=4.0), CTRL, SQUARE).tau_e, mono.tau_e)
           for c in ('split_hold', 'split_extrapolate', 'split_torque')}
    assert err['split_extrapolate'] < 1e-4
    assert err['split_extrapolate'] < min(err['split_hold'], err['split_torque'])


def test_batch_equals_single_runs():
    """Passes if each batch summary equals the single run's RMSE and min eps to 1e-12."""
    plant = _plant(duration=1.0)
    sets = [dataclasses.replace(CTRL, f_r=f) for f in (0.0, 0.1, 0.26)] + [
        ControllerParams(compensation='none')]
    batch = simulate_batch(plant, sets, SQUARE)
    for i, c in enumerate(sets):
        r = simulate(plant, c, SQUARE)
        assert batch['rmse_tau_err'][i] == pytest.approx(m.rmse(r.tau_err), abs=1e-12)
        assert batch['min_eps_frc'][i] == pytest.approx(m.min_eps(r.eps_frc), abs=1e-12)


def test_one_sample_delay_shifts_the_applied_torque():
    """Passes if with delay the torque applied at tick k is the command computed at k - 1."""
    plant = _plant(duration=0.05, delay=True)
    r = simulate(plant, ControllerParams(compensation='none'), SQUARE)
    assert r.tau_m[0] == 0.0
    assert r.tau_m[1] == pytest.approx(r.u[0])


def test_no_friction_and_matched_inertia_give_a_near_zero_estimate():
    """Passes if with tau_frc = 0 and J_r = J_m, |tau_frc_hat| < 0.01 N m during motion.

    0.01 N m is 2 % of the estimate the same run produces with LuGre friction.
    """
    env = EnvironmentSchedule.constant(EnvironmentParams(J_e=0.01, k_e=10.0, zeta=1.0))
    ref = ReferenceProfile(kind='sine', amplitude=0.5, frequency=0.5)
    ctrl = ControllerParams(compensation='mrfob', J_r=0.14, omega_q=2 * math.pi * 100)
    clean = simulate(PlantSetup(ActuatorParams(), NoFriction(), env, 4.0, 1e-4), ctrl, ref)
    rough = simulate(PlantSetup(ActuatorParams(), friction_from_preset('lugre', 'simulation'),
                                env, 4.0, 1e-4), ctrl, ref)
    assert np.max(np.abs(clean.theta_dot)) > 0.1  # it moves
    assert np.max(np.abs(clean.tau_frc_hat)) < 0.01
    assert np.max(np.abs(rough.tau_frc_hat)) > 0.4


def test_energy_bookkeeping_matches_a_trapezoid_integral():
    """Passes if recorded E_frc equals the trapezoid integral of theta_dot tau_frc within 1 %."""
    plant = _plant(duration=2.0)
    r = simulate(plant, CTRL, SQUARE)
    trap = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(r.t) * (
        r.theta_dot[1:] * r.tau_frc[1:] + r.theta_dot[:-1] * r.tau_frc[:-1]))])
    assert r.E_frc[-1] > 0.01
    assert abs(r.E_frc[-1] - trap[-1]) < 0.01 * r.E_frc[-1]
    np.testing.assert_allclose(r.eps_frc, r.E_frc - r.E_MRFOB, atol=1e-15)


def test_estimated_velocity_keeps_mrfob_static_error_small():
    """Passes if MR-FOB with velocity estimated from theta leaves < 1e-3 N m static error."""
    sc = load_scenario('fig7')
    plant = dataclasses.replace(sc.plant, velocity_given=False, duration=20.0)
    c = dataclasses.replace(sc.controllers[2].params, velocity='estimated')
    r = simulate(plant, c, sc.reference)
    w = m.window(r.t, 15.0, 20.0)
    sse = m.steady_state_error(r.t[w], r.tau_ref[w], r.tau_e[w], 0.2, 0.1)
    assert np.max(np.abs(sse)) < 1e-3


def test_bad_setup_is_rejected():
    """Passes if bad coupling, period and reference length raise ValueError."""
    with pytest.raises(ValueError, match='coupling'):
        _plant('lockstep')
    with pytest.raises(ValueError, match='multiple'):
        PlantSetup(ActuatorParams(), None, ENV7, 1.0, 2.5e-4)
    with pytest.raises(ValueError):
        simulate(_plant(duration=0.01), CTRL, np.zeros(3))


def test_scenario_file_and_override_set_the_derivative_form(tmp_path):
    """Passes if pd.derivative_on in a file and with_derivative_on reach every controller.

    A bad value is refused naming the file and the choices; with_derivative_on(None) leaves
    the scenario as it is.
    """
    text = (Path(scenario_dir()) / 'fig7.yaml').read_text()
    assert 'omega_d: 628.3185307179586}' in text
    path = tmp_path / 'fig7_measurement.yaml'
    path.write_text(text.replace('omega_d: 628.3185307179586}',
                                 'omega_d: 628.3185307179586, derivative_on: measurement}'))
    sc = load_scenario(path)
    assert {c.params.pd.derivative_on for c in sc.controllers} == {'measurement'}
    fig7 = load_scenario('fig7')
    assert {c.params.pd.derivative_on for c in fig7.controllers} == {'error'}
    assert with_derivative_on(fig7, None) is fig7
    override = with_derivative_on(fig7, 'measurement')
    assert [c.params for c in override.controllers] == [c.params for c in sc.controllers]
    assert override.title.endswith('(D on the measurement)')
    path.write_text(text.replace('omega_d: 628.3185307179586}',
                                 'omega_d: 628.3185307179586, derivative_on: tau_e}'))
    with pytest.raises(ValueError, match=r"fig7_measurement.yaml: derivative_on 'tau_e' is "
                                         'not one of error, measurement'):
        load_scenario(path)


def test_an_unstable_sampled_loop_is_refused_unless_asked_for():
    """omega_q above the bound: simulate and simulate_batch refuse it (the node's rule)."""
    fast = dataclasses.replace(CTRL, omega_q=4000.0)  # > 3637 rad/s at 2 kHz, no delay
    plant = _plant(duration=0.2)
    with pytest.raises(ValueError, match=r'fast: sampled loop unstable at 2000 Hz, no delay: '
                                         r'pole at z = .*omega_q < ~3636 rad/s'):
        simulate(plant, fast, SQUARE, label='fast')
    with pytest.raises(ValueError, match='controller set 1: sampled loop unstable'):
        simulate_batch(plant, [CTRL, fast], SQUARE)
    run = simulate(plant, fast, SQUARE, allow_unstable=True)
    assert np.max(np.abs(run.tau_frc_hat)) > 1e3  # it does diverge
    # With the one-sample delay the bound is J_r omega_q T < J_m: 2000 rad/s is already out.
    slow = dataclasses.replace(CTRL, omega_q=2000.0)
    simulate(plant, slow, SQUARE)
    with pytest.raises(ValueError, match='one-tick delay, observer on the command torque'):
        simulate(dataclasses.replace(plant, delay=True), slow, SQUARE)
