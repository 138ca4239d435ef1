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

from mrfob_control.core.compensation import ControllerParams, ForceController
from mrfob_control.core.friction import friction_from_preset
from mrfob_control.core.observer import (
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
