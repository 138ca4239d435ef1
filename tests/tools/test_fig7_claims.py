"""The paper's Fig. 7 claims under both PD derivative forms (mrfob_tools.fig7_claims)."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from mrfob_tools import fig7_claims as fc
from mrfob_tools import metrics as m
from mrfob_tools.linear_loop import closed_loop, overshoot_pct
from mrfob_tools.offline.runner import simulate
from mrfob_tools.offline.scenario import load_scenario, run_scenario, with_derivative_on
from mrfob_tools.reproduce import metric_rows


@pytest.fixture(scope='module')
def fig7():
    sc = load_scenario('fig7')
    forms = fc.compare_forms(sc)
    return sc, forms, fc.check_claims(sc, forms)


def test_rows_are_the_reproduce_metrics_of_each_form(fig7):
    """Passes if each form's rows equal metric_rows of run_scenario with that form, exactly."""
    sc, forms, _ = fig7
    for form, rows in forms.items():
        s2 = with_derivative_on(sc, form)
        expected = metric_rows(s2, run_scenario(s2))
        assert [{k: r[k] for k in e} for r, e in zip(rows, expected, strict=True)] == expected
    # The measurement form has no kick: tau_m peaks below 6 N m, the error form above 20.
    peaks = {f: max(r['tau_m_peak'] for r in rows if 'tau_m_peak' in r)
             for f, rows in forms.items()}
    assert peaks['measurement'] < 6.0 < 20.0 < peaks['error']


def test_verdicts_of_the_paper_claims_per_form(fig7):
    """Passes if the verdicts are those docs/derivative.md states.

    Both forms: 7a, 7c, '7d only' and '7d vs 7c' hold, 7d ('non-oscillatory') fails; 7b holds
    with D on the error and fails with D on the measurement (soft static error of the
    model-based compensation 0.0507 against PD's 0.0504 N m).
    """
    _, _, claims = fig7
    verdicts = {c.key: c.holds for c in claims}
    assert list(verdicts) == ['7a', '7b', '7c', '7d', '7d only', '7d vs 7c']
    for key in ('7a', '7c', '7d only', '7d vs 7c'):
        assert verdicts[key] == {'error': True, 'measurement': True}, key
    assert verdicts['7d'] == {'error': False, 'measurement': False}
    assert verdicts['7b'] == {'error': True, 'measurement': False}


def _flip(rows, controller, window, **values):
    rows = copy.deepcopy(rows)
    for r in rows:
        if r['controller'] == controller and r['window'] == window:
            r.update(values)
    return rows


def test_each_rule_turns_on_its_numbers(fig7):
    """Passes if changing the numbers a rule reads flips that rule's verdict, and only it."""
    sc, forms, claims = fig7
    rows = forms['error']
    base = {c.key: c.holds['error'] for c in claims}
    pd, model, fr0, frm = (c.label for c in sc.controllers)
    cases = [
        ('7a', _flip(rows, pd, 'stiff', sse=0.0551)),  # PD: the same error in both
        ('7b', _flip(rows, model, 'soft', sse=0.06)),  # model-based above PD
        ('7c', _flip(rows, fr0, 'soft', overshoot_median=4.0)),  # f_r = 0 not oscillating
        ('7d', _flip(_flip(rows, frm, 'soft', overshoot_median=4.0), frm, 'stiff',
                     overshoot_median=4.9)),  # f_r = f_m non-oscillatory
    ]
    for key, changed in cases:
        verdicts = {c.key: c.holds['error'] for c in fc.check_claims(sc, {'error': changed})}
        assert verdicts[key] != base[key], key
        others = {k: v for k, v in verdicts.items() if k not in (key, '7d only', '7d vs 7c')}
        assert others == {k: v for k, v in base.items() if k in others}, key


def test_remedies_make_claim_7d_hold_and_are_the_smallest(fig7):
    """Passes if each value found meets 7d offline, and 0.01 less fails in the linear loop.

    The offline check is an independent run and metrics; 0.01 less overshoots more than 5 %
    in the linear loop (the search stopped at the first value that passes).
    """
    sc, _, _ = fig7
    fixes = fc.remedies(sc)
    assert [(r['form'], r['parameter']) for r in fixes] == [
        ('error', 'f_r'), ('error', 'D'), ('measurement', 'f_r'), ('measurement', 'D')]
    found = [r for r in fixes if r['value'] is not None]
    assert len(found) == 3 and fixes[1]['linear'] is None  # D alone: no fix with the error
    base = sc.controllers[3].params
    envs = sc.plant.environment.params
    for r in found:
        def params(v, r=r):
            pd = dataclasses.replace(base.pd, derivative_on=r['form'],
                                     **({'D': v} if r['parameter'] == 'D' else {}))
            return dataclasses.replace(base, pd=pd,
                                       **({'f_r': v} if r['parameter'] == 'f_r' else {}))
        run = simulate(sc.plant, params(r['value']), sc.reference)
        for w in sc.metrics['windows']:
            mask = m.window(run.t, w['t0'], w['t1'])
            ov = m.overshoot(run.t[mask], run.tau_ref[mask], run.tau_e[mask], 0.1)
            sse = m.steady_state_error(run.t[mask], run.tau_ref[mask], run.tau_e[mask],
                                       0.2, 0.1)
            assert np.median(ov) <= fc.NON_OSCILLATORY
            assert np.mean(np.abs(sse)) <= fc.NULL_SSE
        below = round(r['linear'] - 0.01, 2)
        worst = max(overshoot_pct(closed_loop(0.14, 58.0, 0.26, e.J_e, e.damping, e.k_e,
                                              params(below)), n=4001) for e in envs)
        assert worst > fc.NON_OSCILLATORY


def test_markdown_tables_are_well_formed(fig7):
    """Passes if every table row has its header's number of cells (no stray '|')."""
    sc, forms, claims = fig7
    text = fc.markdown(sc, forms, claims, fc.damping(sc), fc.remedies(sc))
    tables = [block.splitlines() for block in text.split('\n\n') if block.startswith('|')]
    assert len(tables) == 4
    for lines in tables:
        cells = {line.count('|') for line in lines}
        assert len(cells) == 1, lines[0]
    assert len(tables[0]) == 2 + 4 * 2 * 2  # controllers x environments x forms
    assert len(tables[1]) == 2 + len(claims)


def test_a_scenario_without_the_fig7_controllers_is_refused():
    """Passes if the claims refuse a scenario whose controllers are not Fig. 7's, naming it."""
    sc = load_scenario('fig5')
    with pytest.raises(ValueError, match='fig5: not the Fig. 7 set'):
        fc.check_claims(sc, {})
