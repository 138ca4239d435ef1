"""Identification of the protocol simulated offline, with noise: known truths come back.

The right model is chosen, too. The runs through the nodes are test_identification_runs.py.
"""

from __future__ import annotations

from mrfob_tools.identification.identify import identify
from offline_runs import offline_record
import pytest


def test_stribeck_truth_is_recovered_and_chosen():
    """Table I validation (eq. 21): f_c, f_s, f_m, J_m within 2 %, v_s within 10 %."""
    result = identify([offline_record('stribeck', 'validation')])
    fit = result.fits['stribeck']
    for name, truth, tol in (('J_m', 0.14, 0.02), ('f_c', 0.401, 0.02), ('f_s', 0.439, 0.02),
                             ('f_m', 0.26, 0.02), ('v_s', 0.01, 0.10)):
        assert fit[name] == pytest.approx(truth, rel=tol), name
    assert result.cv.chosen == 'stribeck'
    # Held-out errors order the models as their structure does.
    assert result.cv.mean('stribeck') < result.cv.mean('coulomb_viscous') \
        < result.cv.mean('viscous')


def test_lugre_truth_is_recovered_and_chosen():
    """Table I simulation (eq. 18): sigma_0 within 10 %, J_m within 2 %; LuGre chosen."""
    result = identify([offline_record('lugre', 'simulation')])
    fit = result.fits['lugre']
    assert fit['sigma_0'] == pytest.approx(260.0, rel=0.10)
    assert fit['J_m'] == pytest.approx(0.14, rel=0.02)
    assert fit['f_s'] == pytest.approx(0.5, rel=0.02)
    assert result.cv.chosen == 'lugre'
    lo, hi = fit.interval('sigma_0')
    assert lo < fit['sigma_0'] < hi and hi / lo < 1.5  # an interval, and a narrow one


def test_purely_viscous_actuator_chooses_the_simplest_model():
    """Viscous friction only: the one-standard-error rule picks viscous, f_m to 2 %."""
    result = identify([offline_record('viscous', 'validation', f_m=0.3)])
    assert result.cv.chosen == 'viscous'
    assert result.chosen['f_m'] == pytest.approx(0.3, rel=0.02)
    assert result.chosen['J_m'] == pytest.approx(0.14, rel=0.02)
