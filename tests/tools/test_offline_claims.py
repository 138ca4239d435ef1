"""The paper's claims as assertions on the offline scenarios (Figs. 4, 5, 7)."""

from __future__ import annotations

import numpy as np
import pytest

from mrfob_tools import metrics as m
from mrfob_tools.offline.scenario import load_scenario, run_scenario


@pytest.fixture(scope='module')
def fig7():
    sc = load_scenario('fig7')
    return sc, {spec.label: r for spec, r in zip(sc.controllers, run_scenario(sc), strict=True)}


def test_fig4_energy_balance_sign_follows_the_passivity_condition():
    """Passes if eps_frc >= 0 throughout for J_r = 1.1 J_m and < 0 somewhere for 0.9 J_m."""
    (over,) = run_scenario(load_scenario('fig4b'))
    (under,) = run_scenario(load_scenario('fig4a'))
    assert m.min_eps(over.eps_frc) >= 0.0
    assert m.min_eps(under.eps_frc) < -0.01
    assert over.E_frc[-1] > 1.0  # friction did dissipate energy (the check is not vacuous)


def test_fig5_mrfob_cuts_rmse_at_least_three_times():
    """Passes if RMSE(tau_err) of PD is >= 3x that of PD + MR-FOB."""
    pd, mrfob = run_scenario(load_scenario('fig5'))
    assert m.rmse(pd.tau_err) >= 3.0 * m.rmse(mrfob.tau_err)


def _soft_overshoot(sc, r):
    w = m.window(r.t, 0.0, 15.0)
    return np.nanmean(m.overshoot(r.t[w], r.tau_ref[w], r.tau_e[w],
                                  sc.metrics['min_segment']))


def test_fig7_friction_shaping_overshoots_less_on_the_soft_environment(fig7):
    """Passes if mean overshoot on the soft environment is lower with f_r = f_m than f_r = 0."""
    sc, res = fig7
    assert (_soft_overshoot(sc, res['PD + MR-FOB, f_r = f_m'])
            < _soft_overshoot(sc, res['PD + MR-FOB, f_r = 0']))


def test_fig7_model_based_leaves_larger_static_error_than_mrfob(fig7):
    """Passes if the mean |steady-state error| of model-based exceeds both MR-FOB variants' 5x."""
    sc, res = fig7

    def sse(r):
        return np.mean(np.abs(m.steady_state_error(r.t, r.tau_ref, r.tau_e, 0.2,
                                                   sc.metrics['min_segment'])))

    model = sse(res['PD + model-based'])
    assert model > 5.0 * sse(res['PD + MR-FOB, f_r = 0'])
    assert model > 5.0 * sse(res['PD + MR-FOB, f_r = f_m'])
    assert sse(res['PD']) > model  # and PD alone is worse still (paper Fig. 7a vs 7b)


def test_conventional_dob_tracks_worse_than_mrfob():
    """Passes if the DOB (input tau_m only) has >= 2x the tau_err RMSE of the MR-FOB."""
    mrfob, dob = run_scenario(load_scenario('dob_vs_mrfob'))
    assert m.rmse(dob.tau_err) >= 2.0 * m.rmse(mrfob.tau_err)
