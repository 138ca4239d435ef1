"""The controller integrates the time that really elapsed and the torque that really entered.

In real time a tick can come late (a missed timer period) and the actuator can apply less than
the command (clamp, command timeout, lost environment). The observer must then follow the
continuous filter Q(s) over the true interval and see the true torque, instead of reading the
difference as friction and winding up.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_control.core.compensation import (
    ControllerParams,
    ForceController,
    I_DT,
    I_DT_SAMPLE,
    I_RESUME,
    I_TAU_E,
    I_TAU_REF,
    I_THETA_DOT,
    I_VALID,
    N_JOINT_INPUTS,
    S_OBS,
)
from mrfob_control.core.friction import friction_from_preset
from mrfob_control.core.joints import JointControllers
from mrfob_control.core.observer import (
    _HELD,
    N_OBSERVER_STATE,
    observer_advance,
    observer_commit,
    observer_output,
)
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_sim.core.plant import Plant

T = 5e-4  # controller period [s]
OMEGA_Q = 2 * math.pi * 20


def test_filter_follows_elapsed_time_over_irregular_ticks():
    """A constant input x after ticks spaced 1-3 T apart gives z = x (1 - exp(-omega_q t)).

    t is the elapsed time, not the tick count times T: to 1e-12 relative.
    """
    rng = np.random.default_rng(7)
    st = np.zeros(N_OBSERVER_STATE)
    x, J_r = 0.8, 0.154  # tau_m - tau_e = x, theta_dot = 0
    observer_commit(st, 0, J_r, 0.0, OMEGA_Q, x, 0.0, 0.0)  # the first tick, at t = 0
    t, ticks = 0.0, 0
    while t < 0.05:
        dt = T * int(rng.integers(1, 4))
        observer_advance(st, 0, dt, 0.0, False)
        t, ticks = t + dt, ticks + 1
        assert observer_output(st, 0, J_r, OMEGA_Q, 0.0) == st[0]
        observer_commit(st, 0, J_r, 0.0, OMEGA_Q, x, 0.0, 0.0)
    expected = x * (1 - math.exp(-OMEGA_Q * t))
    assert t > 1.5 * ticks * T  # the ticks were irregular, and sparser than T
    assert st[0] == pytest.approx(expected, rel=1e-12)
    assert abs(st[0] - x * (1 - math.exp(-OMEGA_Q * ticks * T))) > 1e-3  # not tick count * T


def test_applied_torque_replaces_the_command_in_the_observer():
    """Told that 0 N m was applied instead of the command, the estimate moves by (1 - a) tau_m."""
    p = ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.0, omega_q=OMEGA_Q)
    a, b = ForceController(p), ForceController(p)
    for k in range(50):
        for c in (a, b):
            c.update(0.6, 0.5 + 1e-3 * k, 1e-3 * k, 0.1, T)
    commanded = b.tau_m
    assert abs(commanded) > 0.1
    ta = a.update(0.6, 0.56, 0.05, 0.1, T)
    tb = b.update(0.6, 0.56, 0.05, 0.1, T, tau_applied=0.0)  # the actuator applied nothing
    decay = math.exp(-OMEGA_Q * T)
    assert tb - ta == pytest.approx(-(1 - decay) * commanded, rel=1e-9)
    assert b.tau_frc_hat - a.tau_frc_hat == pytest.approx(-(1 - decay) * commanded, rel=1e-9)


def _run(drop: float, elapsed: bool, seconds: float = 3.0, seed: int = 1) -> np.ndarray:
    """Fig. 7's soft environment, MR-FOB f_r = f_m; the controller skips ``drop`` of its ticks.

    The plant runs on, holding the last command (a zero-order hold, as an actuator does). With
    ``elapsed`` the controller is told the time since its last tick, else the nominal T.
    """
    rng = np.random.default_rng(seed)
    env = EnvironmentSchedule.constant(EnvironmentParams(J_e=0.001, k_e=5.0, zeta=1.0))
    plant = Plant(ActuatorParams(), friction_from_preset('stribeck', 'validation'), env)
    ctl = ForceController(ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.26,
                                           omega_q=OMEGA_Q, tau_max=50.0))
    tau_m, last, hats = 0.0, 0.0, []
    for k in range(int(seconds / T)):
        t = k * T
        if k == 0 or rng.random() >= drop:
            x = plant.x
            tau_ref = 0.6 + 0.2 * math.copysign(1.0, math.sin(2 * math.pi * 0.2 * t))
            tau_m = ctl.update(tau_ref, plant.tau_e, x[0], x[1], (t - last) if elapsed and k
                               else T)
            last = t
            hats.append(ctl.tau_frc_hat)
        plant.step(tau_m, T)
    return np.array(hats)


def test_dropped_ticks_keep_the_estimate_bounded():
    """20 % of the ticks dropped: |tau_frc_hat| stays <= 2 N m (true friction < 0.7 N m).

    Told the nominal period instead of the elapsed time, the same loop reads every missed
    period as friction: its estimate leaves the bound (the behaviour this test guards against).
    """
    full = _run(0.0, elapsed=True)
    dropped = _run(0.2, elapsed=True)
    nominal = _run(0.2, elapsed=False)
    assert np.max(np.abs(full)) < 1.0
    assert np.max(np.abs(dropped)) <= 2.0
    assert np.max(np.abs(nominal)) > 2.0 * np.max(np.abs(dropped))


def _run_with_gaps(gap_ticks: int, every_ticks: int, seconds: float = 3.0,
                   bumpless: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """As :func:`_run`, but the controller gets no input for ``gap_ticks`` every ``every_ticks``.

    During a gap it holds (commands 0 N m, as the node does on stale input) while the plant
    runs on; returns (tau_frc_hat, true friction torque) at the ticks that ran. Without
    ``bumpless`` the observer's resume flag is cleared after each hold (the old behaviour).
    """
    env = EnvironmentSchedule.constant(EnvironmentParams(J_e=0.001, k_e=5.0, zeta=1.0))
    plant = Plant(ActuatorParams(), friction_from_preset('stribeck', 'validation'), env)
    ctl = ForceController(ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.26,
                                           omega_q=OMEGA_Q, tau_max=50.0))
    tau_m, last, hats, truth = 0.0, 0.0, [], []
    for k in range(int(seconds / T)):
        t = k * T
        if k % every_ticks >= every_ticks - gap_ticks:
            ctl.hold()
            if not bumpless:
                ctl._cs[S_OBS + _HELD] = 0.0  # the resume flag
            tau_m = 0.0
        else:
            x = plant.x
            tau_ref = 0.6 + 0.2 * math.copysign(1.0, math.sin(2 * math.pi * 0.2 * t))
            tau_m = ctl.update(tau_ref, plant.tau_e, x[0], x[1], (t - last) if k else T)
            last = t
            hats.append(ctl.tau_frc_hat)
        plant.step(tau_m, T)
        if len(truth) < len(hats):
            truth.append(plant.tau_frc)  # over the period that tick's command was applied
    return np.array(hats), np.array(truth)


def test_a_hold_resumes_without_a_jump_of_the_estimate():
    """50 ms without input every 250 ms (the plant runs on at 0 N m): |tau_frc_hat| <= 2 N m.

    The true friction stays below 1 N m (its stiction peak here; 0.7 N m while sliding).

    The gaps are what a starved actuator gave in a real-time run by hand. Resuming with the
    held z, the velocity change over the gap enters tau_frc_hat as J_r omega_q delta(theta')
    (here > 5 N m) and decays only with omega_q; the bumpless resume keeps the last estimate.
    """
    hats, truth = _run_with_gaps(gap_ticks=100, every_ticks=500)
    jumped, _ = _run_with_gaps(gap_ticks=100, every_ticks=500, bumpless=False)
    assert np.max(np.abs(truth)) < 1.0
    assert np.max(np.abs(hats)) <= 2.0
    assert np.max(np.abs(jumped)) > 5.0
    # The estimate still tracks the friction between the gaps (RMSE over the ticks that ran).
    assert np.sqrt(np.mean((hats - truth) ** 2)) < 0.5 * np.sqrt(np.mean(truth ** 2)) + 0.05


def _joint(tau_ref: float, tau_e: float, theta_dot: float, dt: float, dt_sample: float,
           resume: bool = False) -> np.ndarray:
    """One row of JointControllers inputs (columns of compensation.I_*)."""
    row = np.zeros(N_JOINT_INPUTS)
    row[I_TAU_REF], row[I_TAU_E], row[I_THETA_DOT] = tau_ref, tau_e, theta_dot
    row[I_VALID], row[I_DT], row[I_DT_SAMPLE] = 1.0, dt, dt_sample
    row[I_RESUME] = 1.0 if resume else 0.0
    return row


def _controllers() -> JointControllers:
    return JointControllers([ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.26,
                                              omega_q=OMEGA_Q)])


def test_a_tick_without_a_new_measurement_changes_no_estimate():
    """dt_sample ~ 0 (the state was already used): tau_frc_hat stays, u follows tau_ref's step.

    With dt = dt_sample the same tick integrates the interval with the old velocity: the
    estimate moves (what the real-time controller did before it had dt_sample).
    """
    a, b = _controllers(), _controllers()
    for k in range(40):
        for c in (a, b):
            c.inputs[0] = _joint(0.6, 0.5, 0.2 + 0.01 * k, T, T)
            c.step()
    hat = a.tau_frc_hat[0]
    a.inputs[0] = _joint(0.9, 0.5, 0.59, T, 1e-6)  # a new reference, no new state
    b.inputs[0] = _joint(0.9, 0.5, 0.59, T, T)
    a.step(), b.step()
    assert abs(a.tau_frc_hat[0] - hat) < 1e-3 * abs(hat) + 1e-6
    assert abs(b.tau_frc_hat[0] - hat) > 10 * abs(a.tau_frc_hat[0] - hat)
    assert a.u[0] > 0.3  # the PD answered the reference step (P 5 * 0.3 ...)


def test_a_starved_joint_resumes_with_the_estimate_it_had():
    """33 ms without a tick while the velocity fell by 1.1 rad/s: resume keeps tau_frc_hat.

    Integrating the whole gap at once (resume off) reads J_r omega_q delta(theta') as
    friction: > 10 N m here, as measured in a real-time run by hand.
    """
    a, b = _controllers(), _controllers()
    for _ in range(40):
        for c in (a, b):
            c.inputs[0] = _joint(0.6, 0.5, -0.3, T, T)
            c.step()
    hat = a.tau_frc_hat[0]
    gap = 0.033
    a.inputs[0] = _joint(0.6, 0.5, -1.4, gap, gap, resume=True)
    b.inputs[0] = _joint(0.6, 0.5, -1.4, gap, gap, resume=False)
    a.step(), b.step()
    assert a.tau_frc_hat[0] == pytest.approx(hat, abs=1e-12)
    assert abs(b.tau_frc_hat[0] - hat) > 10.0
