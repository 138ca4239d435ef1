"""Identify -> tune -> Fig. 7 closed in one call, on an actuator that is not in Table I."""

from __future__ import annotations

import json

from mrfob_tools.passivity_cli import main as passivity_main
from mrfob_tools.tuning.close_loop import close_loop
from mrfob_tools.tuning.problem import SweepGrid
import pytest
from recorded_runs import identification_recording, SECOND as TRUTH
import yaml


def test_tuned_setting_is_passive_and_no_worse_than_the_papers_on_fig7(tmp_path,
                                                                       tmp_path_factory):
    """On the true actuator the tuned objective <= the paper's; passivity exits 0; J_m in 5 %.

    From the compressed protocol at 1 kHz recorded on that actuator (shared with
    tests/identification/test_identification_runs.py, whose 'second' actuator it is).
    """
    run = identification_recording(tmp_path_factory, 'second', TRUTH)
    assert yaml.safe_load((run / 'protocol.yaml').read_text())['actuator'][
        'ros__parameters'].items() >= TRUTH.items()  # the recording is of the truth
    report = close_loop(tmp_path, actuator_params=TRUTH, bag=run / 'bag', log=lambda m: None,
                        grid=SweepGrid(J_r=(1.06, 2.0, 3), f_r=(0.0, 2.0, 3),
                                       omega_q_hz=(5.0, 40.0, 3)))
    rows = [r.split('|') for r in report.read_text().splitlines()
            if r.startswith(('| tuned', '| paper')) and '| whole |' in r]
    objective = {r[1].strip(): float(r[9]) for r in rows}
    assert set(objective) == {'tuned', 'paper'}
    assert objective['tuned'] <= objective['paper']
    ctl = yaml.safe_load((tmp_path / 'tune' / 'controller.yaml').read_text())
    c = ctl['controller']['ros__parameters']
    assert c['J_m'] == pytest.approx(0.09, rel=0.05)
    assert passivity_main(['--J_m', str(c['J_m']), '--k', str(c['k']), '--J_r', str(c['J_r']),
                           '--f_r', str(c['f_r']), '--omega_q', str(c['omega_q']),
                           '--port', 'environment', '--port', 'control']) == 0
    ident = json.loads((tmp_path / 'identification' / 'identification.json').read_text())
    assert ident['chosen'] == 'stribeck'
    assert (tmp_path / 'fig7_tuned_vs_paper.png').stat().st_size > 20_000


def test_a_missing_bag_is_one_line_and_status_2(tmp_path, capsys):
    """``close_loop --bag`` of a folder that is not there: one error line naming it, exit 2."""
    from mrfob_tools.tuning.close_loop import main

    assert main(['--bag', str(tmp_path / 'nope'), '--out', str(tmp_path / 'out')]) == 2
    errors = [ln for ln in capsys.readouterr().err.splitlines() if 'error' in ln]
    assert errors == [f'close_loop: error: no such bag: {tmp_path / "nope"}']
    assert not (tmp_path / 'out' / 'report.md').exists()


def test_the_truth_of_a_recording_is_the_actuator_of_its_protocol_file(tmp_path_factory):
    """``--bag``: the protocol.yaml beside the bag names the actuator that ran (the truth)."""
    from mrfob_tools.identification.protocol import load_actuator_params
    from mrfob_tools.tuning.close_loop import recorded_truth

    run = identification_recording(tmp_path_factory, 'second', TRUTH)
    assert recorded_truth(run / 'bag') == run / 'protocol.yaml'
    assert load_actuator_params(run / 'protocol.yaml').items() >= TRUTH.items()
    assert recorded_truth(run / 'elsewhere' / 'bag') is None
