"""Stability of the sampled loop the controller runs (core.passivity.stability).

Three independent checks of one bound: the loop's eigenvalues against the closed forms of the
free end, sets just inside and just outside the exact bound (as python-control's passivity
tests do at an index +- 1e-6), and the growth rate of time-domain runs with the project's own
kernels (the controller's ``controller_step`` and the simulator's RK4) on both sides of it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.passivity import (
    EnvironmentLocked,
    free_end_bound,
    free_end_omega_q,
    guard,
    loop_poles,
    loop_stability,
    LoopTiming,
    SpringEndFree,
    stable_omega_q,
    SystemParams,
)
from mrfob_control.core.pd import PDParams
from mrfob_tools.offline.sampled_loop import FREE_END_K, run_sampled_loop

J_M, K, T = 0.14, 58.0, 5e-4  # Table I, 2 kHz
TIMINGS = {
    'no delay': LoopTiming(T),
    'one tick, applied': LoopTiming(T, 1, 'applied'),
    'one tick, command': LoopTiming(T, 1, 'command'),
    'no delay, estimated': LoopTiming(T, velocity='estimated'),
}
FREE = (SpringEndFree(),)


def _params(omega_q: float, J_r: float = 0.154, f_r: float = 0.0) -> SystemParams:
    return SystemParams(J_m=J_M, k=K, J_r=J_r, f_r=f_r, omega_q=omega_q)


@pytest.mark.parametrize('delay, torque', [(0, 'command'), (0, 'applied'), (1, 'command'),
                                           (1, 'applied'), (2, 'command')])
@pytest.mark.parametrize('c', [0.05, 0.5, 0.9, 1.5])
def test_free_end_poles_are_the_closed_form(delay, torque, c):
    """Free end, f_r = 0: the loop's poles contain the module docstring's roots, to 1e-9."""
    timing = LoopTiming(T, delay, torque)
    omega_q = c * J_M / (0.154 * T)
    a = math.exp(-omega_q * T)
    expected = {0: [1.0 - c], 1: (np.roots([1.0, -1.0, c]) if torque == 'command'
                                  else np.roots([1.0, -a, c - 1.0 + a])),
                2: np.roots([1.0, -1.0, 0.0, c])}[delay]
    poles = loop_poles(_params(omega_q), PDParams(), timing, SpringEndFree())
    for root in np.atleast_1d(expected):
        assert np.min(np.abs(poles - root)) < 1e-9, (root, poles)
    assert np.min(np.abs(poles - 1.0)) < 1e-9  # the frictionless motor coasts


@pytest.mark.parametrize('delay, torque', [(0, 'command'), (1, 'command'), (1, 'applied'),
                                           (2, 'command')])
@pytest.mark.parametrize('J_r', [0.1, 0.154, 0.5])
def test_free_end_bound_just_inside_and_outside(delay, torque, J_r):
    """Spring end free: stable at the closed-form omega_q (1 - 1e-6), unstable at (1 + 1e-6)."""
    timing = LoopTiming(T, delay, torque)
    limit = free_end_omega_q(_params(1.0, J_r), timing)
    bound, _ = free_end_bound(_params(limit, J_r), timing)
    assert J_r * limit * T == pytest.approx(bound, rel=1e-12)
    pd = PDParams()
    assert loop_stability(_params(limit * (1 - 1e-6), J_r), pd, timing, terminations=FREE).stable
    out = loop_stability(_params(limit * (1 + 1e-6), J_r), pd, timing, terminations=FREE)
    assert not out.stable and 0.0 < out.radius - 1.0 < 1e-5


SETS = [(J_r, f_r, P, D) for J_r in (0.126, 0.154, 0.3) for f_r in (0.0, 0.26)
        for P, D in ((5.0, 0.1), (20.0, 0.5))]


@pytest.mark.parametrize('name', TIMINGS)
@pytest.mark.parametrize('J_r, f_r, P, D', SETS)
def test_sets_on_both_sides_of_the_bound(name, J_r, f_r, P, D):
    """Free and locked: stable at the exact omega_q bound (1 - 1e-6), refused at (1 + 1e-6).

    The refusal names the pole and the bound; where a closed form exists it is within 2 % of
    the exact bound (the spring, the PD and f_r move it little at 2 kHz).
    """
    timing, pd = TIMINGS[name], PDParams(P=P, D=D)
    low, high = stable_omega_q(_params(125.66, J_r, f_r), pd, timing)
    assert low == 0.0 and 500.0 < high < 1e4  # stable from omega_q -> 0 up to the bound
    inside = loop_stability(_params(high * (1 - 1e-6), J_r, f_r), pd, timing)
    outside = loop_stability(_params(high * (1 + 1e-6), J_r, f_r), pd, timing)
    assert inside.stable and not outside.stable
    assert 'pole at z = ' in outside.reason and f'{timing.describe()}' in outside.reason
    closed = free_end_omega_q(_params(high, J_r, f_r), timing)
    if closed is not None:
        assert closed == pytest.approx(high, rel=0.02)
        assert f'omega_q < ~{closed:.4g} rad/s' in loop_stability(
            _params(1.5 * high, J_r, f_r), pd, timing).reason
    verdict = guard(J_M, K, J_r, f_r, high * (1 + 1e-6), timing=timing,
                    pd=_pd_closed(pd))
    assert not verdict.stable and verdict.reason == outside.reason


def _pd_closed(pd: PDParams):
    from mrfob_control.core.passivity import PDClosed

    return PDClosed(P=pd.P, D=pd.D, omega_d=pd.omega_d)


def test_issue_example_is_refused_with_pole_and_bound():
    """omega_q = 1e6 rad/s at 2 kHz (issue 28): refused in every timing, pole and bound named."""
    for timing in TIMINGS.values():
        v = guard(J_M, K, 0.154, 0.0, 1e6, timing=timing)
        assert v.passive and not v.stable and v.warning == ''
        assert 'pole at z = ' in v.reason and '> 1)' in v.reason
    v = guard(J_M, K, 0.154, 0.0, 1e6, timing=TIMINGS['one tick, applied'])
    assert 'omega_q < ~3284 rad/s' in v.reason
    assert guard(J_M, K, 0.154, 0.0, 125.66, timing=TIMINGS['one tick, applied']).stable


def test_pd_instability_is_found_on_the_locked_end_only():
    """A derivative gain too large for 2 kHz is unstable locked, not free (tau_e = 0 there)."""
    pd = PDParams(D=20.0)
    locked = loop_stability(_params(125.66), pd, LoopTiming(T),
                            terminations=(EnvironmentLocked(),))
    free = loop_stability(_params(125.66), pd, LoopTiming(T), terminations=FREE)
    assert not locked.stable and free.stable
    assert 'the PD and the spring make it unstable' in locked.reason


# ------------------------------------------------------------------ time domain
def _run(omega_q: float, environment: str, timing: LoopTiming) -> np.ndarray:
    """Return the commands tau_m[k] of 3000 ticks of the core's controller on the RK4 actuator.

    ``run_sampled_loop``: ForceController.update is controller_step (the nodes' and the offline
    runner's kernel), ActuatorSim the simulator's RK4 with q = q_dot = 0 (locked) or a spring
    of FREE_END_K (free end). Started at theta_dot = 1 rad/s, tau_ref = 0.
    """
    ctl = ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.0, omega_q=omega_q)
    return run_sampled_loop(ctl, timing, J_M, K if environment == 'locked' else FREE_END_K, 3000)


def _rate(x: np.ndarray) -> float:
    """Growth per tick of the fast modes: slope of log max |4th difference of x| in two windows.

    The 4th difference passes the observer's modes near the bound (|arg z| > 1 rad: above
    2000 rad/s at 2 kHz, gain >= 0.8) and removes the mechanical ones (20-50 rad/s, gain
    below 1e-7), which decay at their own rate.
    """
    d = np.abs(np.diff(x, 4))
    early, late = d[500:1000].max(), d[2500:2990].max()
    return (math.log(late) - math.log(early)) / 2000.0


@pytest.mark.parametrize('environment', ['locked', 'free'])
@pytest.mark.parametrize('name', ['no delay', 'one tick, applied', 'one tick, command'])
@pytest.mark.parametrize('side', [-1, 1])
def test_time_domain_grows_at_the_models_rate_on_both_sides(environment, name, side):
    """Runs 0.5 % inside / outside the bound decay / grow at ln |z| of the model's fast pole.

    The pole that crosses the unit circle at the bound is the fastest-growing one of
    |arg z| > 1 rad; the run's rate matches its ln |z| to 5 %.
    """
    timing = TIMINGS[name]
    env = EnvironmentLocked() if environment == 'locked' else SpringEndFree()
    _, high = stable_omega_q(_params(125.66), PDParams(), timing, terminations=(env,))
    omega_q = high * (1 + 0.005 * side)
    poles = loop_poles(_params(omega_q), PDParams(), timing, env)
    radius = max(abs(p) for p in poles if abs(np.angle(p)) > 1.0)
    assert (radius > 1.0) == (side > 0)
    assert (radius > 1.0) == (not loop_stability(_params(omega_q), PDParams(), timing,
                                                 terminations=(env,)).stable)
    measured = _rate(_run(omega_q, environment, timing))
    assert measured == pytest.approx(math.log(radius), rel=0.05)
