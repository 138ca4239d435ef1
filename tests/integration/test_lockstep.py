"""Lockstep closed loop through the real nodes against the offline runner, and live tuning.

The scenario is Fig. 7's protocol compressed to 2 s (square wave at 1 Hz, soft environment
switching to stiff at 1 s) so that every test stays within seconds.
"""

from __future__ import annotations

import dataclasses

from mrfob_control.core.compensation import ForceController
from mrfob_control.core.reference import evaluate
from mrfob_sim.core.plant import ActuatorSim, EnvironmentSim
from mrfob_tools.offline.runner import simulate
from mrfob_tools.offline.scenario import with_derivative_on
from mrfob_tools.stack import run_stack
import numpy as np
import pytest
from short_scenarios import compressed_fig7
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

DURATION = 2.0  # s


@pytest.fixture(scope='module')
def scenario():
    return compressed_fig7(DURATION, switch_at=1.0, frequency=1.0)


@pytest.fixture(scope='module')
def lockstep_runs(scenario):
    spec = scenario.controllers[3]  # PD + MR-FOB, f_r = f_m
    return [run_stack(scenario, spec, timeout=120.0) for _ in range(2)]


def test_lockstep_matches_offline_split_coupling(scenario, lockstep_runs):
    """Every signal of the ROS lockstep run equals the offline runner's to 1e-9 relative."""
    spec = scenario.controllers[3]
    offline = simulate(scenario.plant, spec.params, scenario.reference, label=spec.label)
    run = lockstep_runs[0]
    assert len(run.t) == len(offline.t) == round(DURATION / scenario.plant.controller_period) + 1
    np.testing.assert_allclose(run.t, offline.t, rtol=0, atol=1e-12)
    # The last sample starts no period, so it has no ground truth (E_frc is NaN there).
    assert np.isnan(run.E_frc[-1]) and not np.isnan(run.E_frc[:-1]).any()
    for name in ('tau_ref', 'tau_e', 'tau_err', 'tau_m', 'u', 'tau_frc_hat', 'E_frc'):
        a, b = getattr(run, name)[:-1], getattr(offline, name)[:-1]
        scale = max(np.max(np.abs(b)), 1e-12)
        assert np.max(np.abs(a - b)) <= 1e-9 * scale, name
    rmse_ros = np.sqrt(np.mean(run.tau_err**2))
    rmse_off = np.sqrt(np.mean(offline.tau_err**2))
    assert rmse_ros == pytest.approx(rmse_off, rel=1e-9)
    assert rmse_off > 0.01  # the run moved: steps at 0, 0.5, 1, 1.5 s and a switch at 1 s


def test_two_lockstep_runs_are_identical(lockstep_runs):
    """Two lockstep runs give bit-identical signals (no dependence on timing or load)."""
    a, b = lockstep_runs
    for name in ('t', 'tau_ref', 'tau_e', 'tau_m', 'u', 'tau_frc_hat', 'theta_dot', 'E_frc'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert len(a.t) == round(DURATION * 2000) + 1


class Tuner(Node):
    """Sets controller parameters over its service when simulation time passes given times."""

    def __init__(self, context, plan):
        super().__init__('tuner', context=context)
        from mrfob_interfaces.msg import ControllerState
        from mrfob_control.ros.timing import state_qos
        self.client = AsyncParameterClient(self, 'controller')
        self.plan = list(plan)  # [(t [s], [Parameter, ...]), ...]
        self.results = []
        self.sent_at = []
        self.create_subscription(ControllerState, 'controller_state', self._on_state,
                                 state_qos('lockstep'))

    def _on_state(self, msg):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.plan and t >= self.plan[0][0]:
            _, params = self.plan.pop(0)
            future = self.client.set_parameters(params)
            future.add_done_callback(lambda f: self.results.append(f.result().results))
            self.sent_at.append(t)


def test_live_tuning_is_bumpless_and_rejections_keep_values(scenario):
    """Live J_r, f_r, omega_q changes are bumpless and exact; J_r < J_m is refused.

    Passes if the change applies from one tick on, the run equals a one-step replay with the
    same change at that tick, the torque does not jump, and J_r = 0.1 < J_m is refused with
    its reason while the previous values stay in force.
    """
    spec = scenario.controllers[2]  # PD + MR-FOB, f_r = 0 (J_r = 1.1 J_m)
    new = {'J_r': 0.2, 'f_r': 0.26, 'omega_q': 200.0}
    tuners = []

    def extra(context):
        tuners.append(Tuner(context, [
            (0.52, [Parameter(n, value=v) for n, v in new.items()]),
            (1.2, [Parameter('J_r', value=0.1)]),  # below J_m = 0.14: not passive
        ]))
        return tuners

    run = run_stack(scenario, spec, extra_nodes=extra, timeout=120.0)
    tuner = tuners[0]
    assert len(tuner.results) == 2
    assert all(r.successful for r in tuner.results[0])
    (rejected,) = tuner.results[1]
    assert not rejected.successful
    assert 'passivity' in rejected.reason and 'J_r' in rejected.reason
    assert 'Lemma 1' in rejected.reason

    changed = np.flatnonzero(run.J_r != run.J_r[0])
    assert changed.size > 0
    k_star = int(changed[0])
    assert np.all(run.J_r[k_star:] == new['J_r'])  # the rejected 0.1 never took effect
    assert np.all(run.f_r[k_star:] == new['f_r'])
    assert np.all(run.omega_q[k_star:] == new['omega_q'])
    assert tuner.sent_at[0] <= run.t[k_star] <= tuner.sent_at[0] + 0.01  # applied promptly

    # Independent replay with the one-step core objects, changing the parameters at k_star.
    plant = scenario.plant
    T = plant.controller_period
    act = ActuatorSim(plant.actuator, plant.friction, coupling='split_extrapolate', h=plant.h)
    env = EnvironmentSim(plant.actuator.k, plant.environment, coupling='split_extrapolate',
                         h=plant.h)
    ctrl = ForceController(spec.params)
    tau_m = np.empty(len(run.t))
    for k in range(len(run.t)):
        if k == k_star:
            ctrl.set_params(**new)
        theta, theta_dot = act.x[0], act.x[1]
        q, q_dot = env.x[2], env.x[3]
        tau_e = plant.actuator.k * (theta - q)
        tau_m[k] = ctrl.update(evaluate(scenario.reference, k * T), tau_e, theta, theta_dot, T)
        act.step(tau_m[k], q, q_dot, T)
        env.step(theta, theta_dot, T)
    np.testing.assert_allclose(run.tau_m, tau_m, rtol=0, atol=1e-9)

    # Bumpless: the torque step at the change is of the size of its neighbours, far below
    # the jump a naive (state-preserving) switch would make, -(J_r' w_q' - J_r w_q) theta_dot.
    p = spec.params
    naive = abs((new['J_r'] * new['omega_q'] - p.J_r * p.omega_q) * run.theta_dot[k_star - 1])
    jump = abs(run.tau_m[k_star] - run.tau_m[k_star - 1])
    neighbours = np.max(np.abs(np.diff(run.tau_m[k_star - 20:k_star])))
    assert naive > 0.05  # the change happened while the motor moved
    assert jump < 0.2 * naive
    assert jump <= 3.0 * neighbours + 1e-6


def test_lockstep_with_the_derivative_on_the_measurement_matches_offline(scenario):
    """With derivative_on = measurement every lockstep signal equals the offline runner's.

    Passes to 1e-9 relative, as for the default form, and the run is not the default one:
    no 0.4 N m step kicks tau_m above 6 N m (the error form's kick is 21.6 N m).
    """
    sc = with_derivative_on(scenario, 'measurement')
    spec = sc.controllers[3]
    run = run_stack(sc, spec, timeout=120.0)
    offline = simulate(sc.plant, spec.params, sc.reference, label=spec.label)
    assert len(run.t) == len(offline.t)
    for name in ('tau_ref', 'tau_e', 'tau_err', 'tau_m', 'u', 'tau_frc_hat', 'E_frc'):
        a, b = getattr(run, name)[:-1], getattr(offline, name)[:-1]
        scale = max(np.max(np.abs(b)), 1e-12)
        assert np.max(np.abs(a - b)) <= 1e-9 * scale, name
    assert np.max(np.abs(run.tau_m)) < 6.0
    error_form = simulate(scenario.plant, scenario.controllers[3].params, scenario.reference)
    assert np.max(np.abs(error_form.tau_m)) > 20.0


def test_live_derivative_on_switch_is_exact_and_bumpless(scenario):
    """ros2 param set derivative_on while running: exact and without a jump of tau_m.

    The switches come at 0.27 s (to measurement) and 1.27 s (back to error), on plateaus of
    tau_ref. Passes if the run equals a one-step replay switching on the tick after each set
    to 1e-9 N m, tau_m on the 40 ticks after each switch equals that of a replay without
    this switch (to 1e-9 N m: the derivative filter carries over), the steps at 0.5 s and 1 s kick
    tau_m less than 6 N m and the one at 1.5 s more than 20 N m (the form did change), and
    an unknown form is refused naming the choices.
    """
    spec = scenario.controllers[3]
    tuners = []

    def extra(context):
        tuners.append(Tuner(context, [
            (0.27, [Parameter('derivative_on', value='measurement')]),
            (0.8, [Parameter('derivative_on', value='Measurement')]),  # refused
            (1.27, [Parameter('derivative_on', value='error')]),
        ]))
        return tuners

    run = run_stack(scenario, spec, extra_nodes=extra, timeout=120.0)
    tuner = tuners[0]
    assert len(tuner.results) == 3
    assert tuner.results[0][0].successful and tuner.results[2][0].successful
    (refused,) = tuner.results[1]
    assert not refused.successful and 'not one of error, measurement' in refused.reason

    plant = scenario.plant
    T = plant.controller_period
    n = len(run.t)

    def replay(switches):
        act = ActuatorSim(plant.actuator, plant.friction, coupling='split_extrapolate',
                          h=plant.h)
        env = EnvironmentSim(plant.actuator.k, plant.environment, coupling='split_extrapolate',
                             h=plant.h)
        ctrl = ForceController(spec.params)
        tau_m = np.empty(n)
        for k in range(n):
            if k in switches:
                ctrl.set_params(pd=dataclasses.replace(ctrl.params.pd,
                                                       derivative_on=switches[k]))
            theta, theta_dot = act.x[0], act.x[1]
            tau_e = plant.actuator.k * (theta - env.x[2])
            tau_m[k] = ctrl.update(evaluate(scenario.reference, k * T), tau_e, theta,
                                   theta_dot, T)
            act.step(tau_m[k], env.x[2], env.x[3], T)
            env.step(theta, theta_dot, T)
        return tau_m

    k1, k2 = (int(np.searchsorted(run.t, t, side='right')) for t in tuner.sent_at[::2])
    np.testing.assert_allclose(run.tau_m, replay({k1: 'measurement', k2: 'error'}),
                               rtol=0, atol=1e-9)
    # Without the switch at k: no switch at all for k1, the first switch only for k2.
    for k, base in ((k1, replay({})), (k2, replay({k1: 'measurement'}))):
        np.testing.assert_allclose(run.tau_m[k - 1:k + 40], base[k - 1:k + 40], rtol=0,
                                   atol=1e-9)
    steps = np.flatnonzero(np.diff(run.tau_ref)) + 1
    kicks = {round(float(run.t[s]), 1): float(np.max(np.abs(run.tau_m[s:s + 3])))
             for s in steps[1:]}
    assert sorted(kicks) == [0.5, 1.0, 1.5]
    assert kicks[0.5] < 6.0 and kicks[1.0] < 6.0 and kicks[1.5] > 20.0, kicks
