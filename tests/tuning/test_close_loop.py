"""Identify -> tune -> Fig. 7 closed in one call, on an actuator that is not in Table I."""

from __future__ import annotations

import json

from mrfob_tools.passivity_cli import main as passivity_main
from mrfob_tools.tuning.close_loop import close_loop
from mrfob_tools.tuning.problem import SweepGrid
import pytest
import yaml

TRUTH = {'J_m': 0.09, 'friction_model': 'stribeck', 'friction.f_c': 0.25,
         'friction.f_s': 0.35, 'friction.v_s': 0.03, 'friction.f_m': 0.08}


def test_tuned_setting_is_passive_and_no_worse_than_the_papers_on_fig7(tmp_path):
    """On the true actuator the tuned objective <= the paper's; passivity exits 0; J_m in 5 %."""
    report = close_loop(tmp_path, actuator_params=TRUTH, compressed=True,
                        protocol_rate_hz=1000.0, log=lambda m: None,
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
