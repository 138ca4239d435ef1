"""Identification from real runs: the protocol through the nodes, recorded, then identify.

Three simulated actuators, each run once (compressed protocol at 1 kHz, noisy sensors:
1e-4 rad, 2e-3 rad/s, 5e-3 N m): Table I's validation column (eq. 21), Table I's simulation
column (LuGre, eq. 18), and a friction set that is not in Table I, given as a params file.
"""

from __future__ import annotations

import json

from mrfob_tools.identification.cli import main as identify_main
import pytest
from recorded_runs import identification_recording, SECOND
import yaml

# 'second' is also the truth of tests/tuning/test_close_loop.py, which tunes from its recording.
RUNS = {
    'validation': None,
    'lugre': {'friction_model': 'lugre', 'friction_preset': 'simulation'},
    'second': SECOND,
}


def _run(tmp_path_factory, name):
    run = identification_recording(tmp_path_factory, name, RUNS[name])
    out = tmp_path_factory.mktemp(name) / 'id'
    assert identify_main([str(run / 'bag'), '--out', str(out), '--quiet']) == 0
    protocol = yaml.safe_load((run / 'protocol.yaml').read_text())
    result = json.loads((out / 'identification.json').read_text())
    return protocol['actuator']['ros__parameters'], result


@pytest.fixture(scope='module', params=sorted(RUNS))
def run(request, tmp_path_factory):
    return request.param, *_run(tmp_path_factory, request.param)


def _value(result, model, name):
    return result['fits'][model]['parameters'][name]['value']


def test_identified_parameters_are_within_the_bounds(run):
    """Eq. (21) sets: f_c, f_s, f_m, J_m within 5 %, v_s within 20 %; LuGre: sigma_0 in 25 %.

    The truth is what the simulated actuator ran with (protocol.yaml, the params file).
    """
    name, actuator, result = run
    if name == 'lugre':
        assert actuator['friction_model'] == 'lugre'
        assert _value(result, 'lugre', 'sigma_0') == pytest.approx(260.0, rel=0.25)
        assert _value(result, 'lugre', 'J_m') == pytest.approx(0.14, rel=0.05)
        assert result['chosen'] == 'lugre'
        return
    truth = {'J_m': 0.14, 'f_c': 0.401, 'f_s': 0.439, 'f_m': 0.26, 'v_s': 0.01}
    if name == 'second':
        truth = {'J_m': 0.09, 'f_c': 0.25, 'f_s': 0.35, 'f_m': 0.08, 'v_s': 0.03}
        assert {k: actuator[k] for k in SECOND} == SECOND  # the file is what ran
    for key, want in truth.items():
        tol = 0.20 if key == 'v_s' else 0.05
        assert _value(result, 'stribeck', key) == pytest.approx(want, rel=tol), key
    assert result['chosen'] == 'stribeck'
    assert result['friction_yaml']['controller']['J_m'] == pytest.approx(truth['J_m'], rel=0.05)


def test_the_bag_was_noisy_and_identify_saw_the_noise(run):
    """The velocity noise identify estimates is that of 2e-3 rad/s after its filter (~0.1)."""
    _, actuator, result = run
    assert actuator['noise.theta_dot'] == 2e-3 and actuator['noise.tau_e'] == 5e-3
    sigma_v = result['signals'][0]['sigma_v']
    assert 1e-4 < sigma_v < 5e-4
