"""A starved controller scales its gains down with the time between ticks (real time only).

A loop that samples and holds every dt has a sampled loop gain that grows with dt; against the
stiff environment of Fig. 7 the paper's gains go unstable at a few tens of hertz. With
:func:`gain_scale` the gains fall as 1/dt beyond ``periods`` periods and the loop degrades
towards the stable feed-forward instead.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mrfob_control.core.compensation import (
    CommandHold,
    ControllerParams,
    ForceController,
    gain_scale,
    I_DT,
    I_DT_SAMPLE,
    I_GAIN_CUT,
    I_TAU_E,
    I_TAU_REF,
    I_THETA,
    I_THETA_DOT,
    I_VALID,
)
from mrfob_control.core.filters import lowpass_difference_step, N_FILTER_STATE
from mrfob_control.core.friction import friction_from_preset
from mrfob_control.core.joints import JointControllers
from mrfob_control.core.pd import N_PD_STATE, pd_step
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_sim.core.plant import Plant

T = 5e-4  # controller period [s]
PARAMS = ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.26, omega_q=2 * math.pi * 20,
                          tau_max=50.0)


def test_gain_scale_is_one_up_to_the_bound_then_falls_as_one_over_dt():
    assert gain_scale(T, 0.002) == 1.0
    assert gain_scale(0.002, 0.002) == 1.0
    assert gain_scale(0.004, 0.002) == pytest.approx(0.5, rel=1e-15)
    assert gain_scale(0.04, 0.002) == pytest.approx(0.05, rel=1e-15)
    assert gain_scale(10.0, 0.0) == 1.0  # 0: off


def _hold_after(intervals, period=T) -> float:
    hold = CommandHold(period)
    for dt in intervals:
        h = hold.update(dt)
    return h


def test_the_hold_is_the_time_weighted_mean_interval():
    """sum(dt^2) / sum(dt) over a window far shorter than the memory; T when punctual."""
    assert _hold_after([T] * 5000) == pytest.approx(T, rel=1e-12)
    pattern = [0.015, 3e-4, 3e-4, 3e-4] * 400  # starved: bursts after 15 ms gaps
    assert _hold_after(pattern) == pytest.approx(
        sum(d * d for d in pattern[:4]) / sum(pattern[:4]), rel=0.02)  # 14.3 ms
    assert _hold_after([0.03, 0.002, 0.002, 0.002, 0.002, 0.002] * 100, 0.002) == \
        pytest.approx((0.03 ** 2 + 5 * 0.002 ** 2) / 0.04, rel=0.05)  # 30 ms of every 40


def test_one_late_tick_barely_moves_the_hold():
    """A preempted tick (3, 10 ms) among punctual ones stays below 2 ms; 40 ms does not.

    After a long punctual run the sums are about 0.1 T and 0.1 (memory 0.1 s), so one gap g
    gives (0.1 T e^(-g/0.1) + g^2) / (0.1 e^(-g/0.1) + g): 0.58, 1.45 and 11.8 ms.
    """
    for gap in (0.003, 0.010, 0.040):
        decay = math.exp(-gap / 0.1)
        expected = (0.1 * T * decay + gap ** 2) / (0.1 * decay + gap)
        assert _hold_after([T] * 2000 + [gap]) == pytest.approx(expected, rel=5e-3)
        assert (gain_scale(expected, 0.002) == 1.0) == (gap < 0.02)
    after = _hold_after([T] * 2000 + [0.040] + [T] * 2000)  # 1 s later: forgotten
    assert after == pytest.approx(T, rel=0.01)


def test_the_pd_on_one_clock_is_the_textbook_filter_to_the_bit():
    """pd_step with dt_sample = dt equals lowpass_difference_step on e, bit for bit.

    (Lockstep and the offline runner pass dt_sample = dt: their numbers must not move.)
    """
    rng = np.random.default_rng(3)
    st, ref = np.zeros(N_PD_STATE), np.zeros(N_FILTER_STATE)
    omega_d, P, D = 2 * math.pi * 100, 5.0, 0.1
    for _ in range(20000):
        tau_ref, tau_e = rng.normal(0.6, 0.3), rng.normal(0.5, 0.4)
        dt = float(rng.choice([T, 1.3e-3, 7e-5]))
        u = pd_step(st, 0, P, D, omega_d, False, tau_ref, tau_e, dt, dt)
        e = tau_ref - tau_e
        assert u == tau_ref + P * e + D * lowpass_difference_step(ref, 0, e, omega_d, dt)


def _fill(c: JointControllers, k: int, dt: float, cut: float) -> None:
    x = c.inputs[0]
    x[I_TAU_REF] = 0.6 + 0.3 * math.sin(0.01 * k)
    x[I_TAU_E], x[I_THETA], x[I_THETA_DOT] = 0.5 + 0.1 * math.cos(0.02 * k), 0.001 * k, \
        0.3 * math.sin(0.015 * k)
    x[I_VALID], x[I_DT], x[I_DT_SAMPLE], x[I_GAIN_CUT] = 1.0, dt, dt, cut


def test_a_scaled_tick_equals_a_bumpless_retune_to_the_scaled_gains():
    """Ticks with s = 1, 0.25, 0.5, 1 ... equal set_params(P s, D s, omega_q s) before each.

    Two independent paths: the kernel's gain cut, and the node's bumpless retune of the
    parameters; tau_m, u and tau_frc_hat agree to 1e-12 N m on every tick.
    """
    a, b = JointControllers([PARAMS]), JointControllers([PARAMS])
    scales = [1.0] * 30 + [0.25, 0.25, 0.5, 1.0, 1.0, 0.1, 1.0] + [1.0] * 10
    for k, s in enumerate(scales):
        dt = T if s == 1.0 else 0.002 / s
        _fill(a, k, dt, 1.0 - s)
        b.set_params(0, PARAMS.with_gains_scaled(s))
        _fill(b, k, dt, 0.0)
        ta, tb = float(a.step()[0]), float(b.step()[0])
        assert ta == pytest.approx(tb, abs=1e-12), k
        assert a.u[0] == pytest.approx(b.u[0], abs=1e-12)
        assert a.tau_frc_hat[0] == pytest.approx(b.tau_frc_hat[0], abs=1e-12)


def test_full_gains_leave_the_controller_unchanged_to_the_bit():
    """Gain cut 0 on every tick: the same numbers as ForceController.update (no gain cut)."""
    a, b = JointControllers([PARAMS]), ForceController(PARAMS)
    for k in range(200):
        _fill(a, k, T, 0.0)
        x = a.inputs[0]
        assert float(a.step()[0]) == b.update(x[I_TAU_REF], x[I_TAU_E], x[I_THETA],
                                              x[I_THETA_DOT], T)
        assert a.tau_frc_hat[0] == b.tau_frc_hat


def test_a_retune_while_scaled_is_bumpless():
    """set_params(J_r 0.2, omega_q 200) while s = 0.2: tau_frc_hat keeps its value (1e-6)."""
    c = JointControllers([PARAMS])
    for k in range(40):
        _fill(c, k, T if k < 30 else 20 * T, 0.0 if k < 30 else 0.8)
        c.step()
    hat = c.tau_frc_hat[0]
    c.set_params(0, dataclasses.replace(PARAMS, J_r=0.2, omega_q=200.0))
    x = c.inputs[0]
    x[I_DT_SAMPLE] = 1e-9  # no new measurement: the estimate can only move by a bump
    x[I_DT] = 20 * T
    c.step()
    assert c.tau_frc_hat[0] == pytest.approx(hat, abs=1e-6)


def _loop(every: int, interval: float, mode: str, seconds: float = 3.0) -> tuple[float, float]:
    """Fig. 7's stiff environment; the controller ticks every ``every`` periods (starved).

    The plant runs on at T holding the last command; returns (max |tau_e|, max
    |tau_frc_hat|) [N m] after 0.5 s. ``interval``: gain_scale_interval [s] (0: full gains).
    """
    env = EnvironmentSchedule.constant(EnvironmentParams(J_e=1.0, k_e=100.0, d_e=20.0))
    plant = Plant(ActuatorParams(), friction_from_preset('stribeck', 'validation'), env)
    ctl = JointControllers([dataclasses.replace(PARAMS, compensation=mode)])
    x = ctl.inputs[0]
    tau_m, tau_e, hat = 0.0, [], []
    for k in range(int(seconds / T)):
        if k % every == 0:
            dt = every * T if k else T
            x[I_TAU_REF] = 0.6 + 0.2 * math.copysign(1.0, math.sin(2 * math.pi * 0.5 * k * T))
            x[I_TAU_E], x[I_THETA], x[I_THETA_DOT] = plant.tau_e, plant.x[0], plant.x[1]
            x[I_VALID], x[I_DT], x[I_DT_SAMPLE] = 1.0, dt, dt
            x[I_GAIN_CUT] = 1.0 - gain_scale(dt, interval)
            tau_m = float(ctl.step()[0])
            hat.append(ctl.tau_frc_hat[0])
        plant.step(tau_m, T)
        tau_e.append(plant.tau_e)
    settled = int(0.5 / T)  # after the start-up transient (a full-gain first tick)
    return float(np.max(np.abs(tau_e[settled:]))), float(np.max(np.abs(hat[settled // every:])))


@pytest.mark.parametrize(('mode', 'every'), [('mrfob', 40), ('none', 80)])
def test_a_starved_loop_stays_stable_with_scaled_gains(mode, every):
    """MR-FOB at 50 Hz, PD at 25 Hz: unstable at full gains, bounded when scaled.

    Full gains: tau_frc_hat > 20 N m (MR-FOB) or tau_e > 20 N m (PD) where the 2 kHz loop
    stays below 1 N m; scaled (gain_scale_interval 2 ms): |tau_e| <= 1.5, |tau_frc_hat| <= 1 N m.
    """
    full_e, full_hat = _loop(every, 0.0, mode)
    e, hat = _loop(every, 0.002, mode)
    assert max(full_e, full_hat) > 20.0
    assert e <= 1.5
    assert hat <= 1.0
    nominal_e, _ = _loop(1, 0.002, mode)
    assert nominal_e < 1.0


def test_a_late_state_is_differenced_over_its_own_interval():
    """A state that changed by 0.3 N m over 15 ms arrives 0.3 ms after the last tick.

    The PD's derivative differences tau_e over dt_sample (15 ms: 20 N m/s, D d_f <= 2 N m);
    over the tick's dt (the old way) it read 1000 N m/s and D d_f > 10 N m: the kick that,
    repeated at every burst of a starved loop, drove the stiff segment unstable.
    """
    kicks = []
    for dt_sample in (0.015, 0.0003):
        c = JointControllers([dataclasses.replace(PARAMS, compensation='none')])
        x = c.inputs[0]
        x[I_TAU_REF], x[I_TAU_E], x[I_VALID] = 0.6, 0.5, 1.0
        for _ in range(40):
            x[I_DT] = x[I_DT_SAMPLE] = T
            c.step()
        x[I_DT], x[I_DT_SAMPLE] = 0.015, 1e-6  # a late tick, no new state
        c.step()
        x[I_TAU_E], x[I_DT], x[I_DT_SAMPLE] = 0.8, 0.0003, dt_sample  # the state, just after
        c.step()
        kicks.append(c.u[0] - (0.6 + PARAMS.pd.P * (0.6 - 0.8)))  # D d_f [N m]
    assert abs(kicks[0]) <= PARAMS.pd.D * 20.0
    assert abs(kicks[1]) > 10.0
