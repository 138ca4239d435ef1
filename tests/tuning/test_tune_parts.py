"""The tuning's parts against independent computations: metrics, kernel, passivity filter."""

from __future__ import annotations

import numpy as np
import pytest

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.passivity import check_mrfob_parameters, sampled_guard_cases
from mrfob_tools import metrics as m
from mrfob_tools.offline.runner import simulate, simulate_batch
from mrfob_tools.tuning.admissible import admissibility
from mrfob_tools.tuning.kernel import step_metrics
from mrfob_tools.tuning.pareto import pareto_front
from mrfob_tools.tuning.problem import build_problem, SweepGrid, TuneError
from mrfob_tools.tuning.sweep import evaluate_chunk, payload
from tune_inputs import write_friction


@pytest.fixture(scope='module')
def problem(tmp_path_factory):
    path = write_friction(tmp_path_factory.mktemp('tune') / 'friction.yaml')
    return build_problem(path, grid=SweepGrid(J_r=(1.06, 2.0, 2), f_r=(0.0, 1.0, 2),
                                              omega_q_hz=(10.0, 40.0, 2)))


def test_kernel_metrics_equal_simulate_and_the_metrics_module(problem):
    """Per setting: RMSE = simulate_batch's; static error, overshoot = metrics.py on simulate."""
    settings, _ = problem.settings()
    got = evaluate_chunk(payload(problem), settings)
    ctl = [ControllerParams(compensation='mrfob', pd=problem.pd, model=problem.model,
                            J_r=float(s[0]), f_r=float(s[1]), omega_q=float(s[2]))
           for s in settings]
    batch = simulate_batch(problem.plant, ctl, problem.reference)
    np.testing.assert_array_equal(got[:, 0], batch['rmse_tau_err'])
    np.testing.assert_array_equal(got[:, 3], batch['max_abs_tau_e'])
    for i in (0, 3, len(ctl) - 1):
        r = simulate(problem.plant, ctl[i], problem.reference)
        ess = m.steady_state_error(r.t, r.tau_ref, r.tau_e, 0.2, min_duration=0.1)
        os = m.overshoot(r.t, r.tau_ref, r.tau_e, min_duration=0.1)
        assert got[i, 1] == pytest.approx(np.mean(np.abs(ess)), rel=1e-12)
        assert got[i, 2] == pytest.approx(np.nanmean(os), rel=1e-12)
        assert got[i, 2] > 1.0  # the square wave overshoots: not a comparison of zeros


def test_step_metrics_of_a_hand_made_response():
    """Two steps 0 -> 1 -> 0 with 20 % overshoot and 0.1 static error: closed-form values."""
    r = np.r_[np.ones(10), np.zeros(10)]
    y = np.r_[0.0, 1.2, np.full(8, 0.9), 1.0, -0.2, np.full(8, 0.1)]
    ess, os, n = step_metrics(r, y, 5, 0.2)
    # step 1: from y = 0 to 1, static error 1 - 0.9; step 2: from y = 1 to 0, error -0.1.
    assert n == 2 and ess == pytest.approx(0.1) and os == pytest.approx(20.0)


def test_filter_agrees_with_the_guard_and_the_margin_is_exact(problem):
    """Kept = both guard checks pass with margin m; at (1 + m) J_lo (1 +- 1e-3) it flips."""
    T = problem.period
    J_m, k = problem.J_m, problem.k
    rows = []
    for wq in (2 * np.pi * 20, 2 * np.pi * 100, 2 * np.pi * 300):
        for f_r in (0.0, 0.26):
            for ratio in (0.95, 0.999, 1.001, 1.2, 5.0, 7.0):
                rows.append((ratio * J_m, f_r, wq))
    settings = np.array(rows)
    adm = admissibility(settings, J_m, k, T, 0.0)
    for (J_r, f_r, wq), kept in zip(settings, adm.kept, strict=True):
        cont = check_mrfob_parameters(J_m, k, J_r, f_r, wq).passive
        samp = check_mrfob_parameters(J_m, k, J_r, f_r, wq, sample_period=T,
                                      cases=sampled_guard_cases()).passive
        assert kept == (cont and samp), (J_r / J_m, f_r, wq)
    assert adm.J_lo[0] == pytest.approx(J_m, rel=2e-4)  # Lemma 1: J_r >= J_m
    assert np.any(np.isfinite(adm.J_hi))  # the sampled-data upper bound (300 Hz) was found
    lo = adm.J_lo[3]
    edge = np.array([[1.05 * lo * 1.001, 0.0, 2 * np.pi * 20],
                     [1.05 * lo * 0.999, 0.0, 2 * np.pi * 20]])
    assert admissibility(edge, J_m, k, T, 0.05).kept.tolist() == [True, False]


def test_pareto_front_keeps_exactly_the_undominated():
    """A hand-made set: the dominated rows are out, every other row is in."""
    metrics = np.array([[1.0, 0.1, 10.0, 0, 0], [2.0, 0.1, 10.0, 0, 0], [0.5, 0.2, 20.0, 0, 0],
                        [1.0, 0.1, 10.0, 0, 0]])
    margin = np.array([0.1, 0.1, 0.1, 0.5])
    front = pareto_front(metrics, margin, np.ones(4, dtype=bool))
    assert front.tolist() == [False, False, True, True]  # row 0 is beaten by row 3's margin


@pytest.mark.parametrize(('grid', 'words'), [
    ({'J_r': (2.0, 1.0, 5)}, 'J_r range 2 .. 1'),
    ({'f_r': (-1.0, 1.0, 3)}, 'f_r range starts at -1'),
    ({'omega_q_hz': (10.0, float('nan'), 3)}, 'omega_q_hz range'),
    ({'J_r': (1.0, 2.0, 0)}, 'in 0 points'),
])
def test_impossible_ranges_are_refused(grid, words):
    """Ranges that are no range raise TuneError naming them."""
    with pytest.raises(TuneError, match=words):
        SweepGrid(**grid)
