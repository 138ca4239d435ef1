"""The arm experiment: protocol, metrics on hand-made series, MR-FOB against PD, the command."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrfob_tools.arm.cli import main
from mrfob_tools.arm.metrics import arm_metrics
from mrfob_tools.arm.protocol import ArmProtocol, default_controllers, force_profile, \
    surface_schedule
from mrfob_tools.arm.runner import ArmRun, JOINT_FIELDS, run_arm


def test_force_profile_steps_then_a_sine_continuous_with_the_last_step():
    """F_d: the step levels, then offset - amplitude cos(2 pi f (t - t_sine)), per window."""
    p = ArmProtocol()
    t = np.array([0.0, 1.9, 2.0, 4.5, 6.0, 6.5, 7.0, 9.99, 10.0, 12.5, 16.0 + 1.0 / 3.0])
    expected = [5.0, 5.0, 11.0, 5.0, 5.0, 8.0, 11.0, 8 - 3 * math.cos(2 * math.pi * 0.5 * 3.99),
                5.0, 11.0, 8 - 3 * math.cos(2 * math.pi * 0.5 / 3.0)]
    np.testing.assert_allclose(force_profile(p, t), expected, atol=1e-12)
    schedule = surface_schedule(p)
    assert schedule.times == (0.0, 10.0)
    soft, stiff = schedule.params
    assert (soft.k_e, stiff.k_e) == (2000.0, 50000.0)
    # Critically damped on the link side's inertia along the normal.
    assert soft.d_e == pytest.approx(2.0 * math.sqrt(2000.0 * p.inertia_normal))
    assert 0.05 < p.inertia_normal < 1.0
    with pytest.raises(ValueError, match='surfaces entries must be soft or stiff'):
        ArmProtocol(surfaces=('hard',))


def _run(t, f_d, F, tau_ref, tau_s) -> ArmRun:
    n = t.size
    joint = {name: np.zeros((n, 6)) for name in JOINT_FIELDS}
    joint['tau_ref'], joint['tau_s'] = tau_ref, tau_s
    return ArmRun('hand-made', t, f_d, F, np.zeros(n), np.linspace(0.0, 1.0, n),
                  np.zeros((n, 3)), **joint)


def test_metrics_of_a_hand_made_run():
    """Static error, overshoot, RMSE and E_env of series whose values are known by hand."""
    p = ArmProtocol(step_levels=(4.0, 10.0), step_duration=1.0, sine_duration=1.0,
                    surfaces=('soft',))
    t = np.arange(3000) * 1e-3
    f_d = force_profile(p, t)
    F = f_d.copy()
    F[:1001] = 3.9  # first step (0 -> 4 N): 0.1 N short throughout, and the next tick
    F[1001:1100] = 13.0  # second step (4 -> 10 N, from 3.9 N at its first tick): 3 N over
    F[1100:2000] = 10.2  # then 0.2 N too high
    tau_ref = np.ones((3000, 6))
    tau_s = tau_ref - np.array([0.0, 0.1, 0.0, 0.0, 0.0, -0.3])
    a = arm_metrics(p, _run(t, f_d, F, tau_ref, tau_s))
    (w,) = a.windows
    assert w.static_F == pytest.approx((0.1 + 0.2) / 2)
    # First step: 0 -> 4 N from F = 3.9 never passes 4: 0 %; second: 3 / (10 - 3.9) x 100.
    assert w.overshoot == pytest.approx((0.0 + 300.0 / 6.1) / 2)
    assert w.rmse_F_sine == pytest.approx(0.0, abs=1e-12)
    assert w.E_env == pytest.approx(1.0, rel=1e-3)
    np.testing.assert_allclose(a.rmse_tau, [0.0, 0.1, 0.0, 0.0, 0.0, 0.3], atol=1e-12)
    np.testing.assert_allclose(a.static_tau, [0.0, 0.1, 0.0, 0.0, 0.0, 0.3], atol=1e-12)


def test_mrfob_per_joint_cuts_the_static_errors_of_pd_on_the_stiff_surface():
    """The stiff window: MR-FOB (f_r = f_m) beats PD's static force and joint-torque errors."""
    p = ArmProtocol(surfaces=('stiff',))
    by_label = {c.label: c for c in default_controllers(p.arm)}
    pd = arm_metrics(p, run_arm(p, by_label['PD']))
    mrfob = arm_metrics(p, run_arm(p, by_label['PD + MR-FOB, f_r = f_m']))
    assert pd.finite and mrfob.finite
    assert mrfob.windows[0].static_F < 0.75 * pd.windows[0].static_F
    assert mrfob.windows[0].rmse_F_sine < 0.5 * pd.windows[0].rmse_F_sine
    assert np.all(mrfob.rmse_tau_sine < 0.5 * pd.rmse_tau_sine)
    # Static torque errors: PD's is wherever stiction stopped each rotor (up to f_s / (1 + P) =
    # 0.07 N m, small on a joint by chance); MR-FOB's is a few mN m on every joint.
    assert np.max(mrfob.static_tau) < 0.5 * np.max(pd.static_tau)
    assert np.max(mrfob.static_tau) < 5e-3
    assert np.all(mrfob.min_eps_frc >= -1e-9)  # J_r = 1.1 J_m: the observer takes no energy


def test_the_command_refuses_bad_arguments_in_one_line(capsys):
    """Bad values exit 2 with one line naming the option, before any run."""
    assert main(['--mass-error', '-1']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['arm_experiment: error: --mass-error -1.0 must be in (0, 10)']
    with pytest.raises(SystemExit) as stop:
        main(['--jobs', 'many'])
    assert stop.value.code == 2
