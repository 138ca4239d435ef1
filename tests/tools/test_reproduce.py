"""``reproduce`` command: files written, table printed, one-line errors with exit status 2."""

from __future__ import annotations

import json

import numpy as np

from mrfob_tools.reproduce import main


def test_reproduce_writes_metrics_and_figure(tmp_path, capsys):
    """Passes if fig5 yields metrics.md/json with the two RMSEs and a PNG, exit status 0."""
    assert main(['--out', str(tmp_path), '--scenario', 'fig5']) == 0
    data = json.loads((tmp_path / 'metrics.json').read_text())
    rows = {r['controller']: r for r in data['metrics']}
    assert rows['PD']['paper_rmse'] == 0.071
    assert rows['PD']['rmse'] > 3.0 * rows['PD + MR-FOB']['rmse'] > 0.0
    png = tmp_path / 'fig5.png'
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    out = capsys.readouterr().out
    assert '| fig5 | PD + MR-FOB | all |' in out
    assert (tmp_path / 'metrics.md').read_text() == out


def test_reproduce_bad_arguments_exit_2_with_one_line(tmp_path, capsys):
    """Passes if a missing --out, an unknown scenario and an unknown flag each exit 2, one line."""
    for argv in ([], ['--out', str(tmp_path), '--scenario', 'fig99'], ['--out', 'x', '--bogus']):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
        assert code == 2
        err = capsys.readouterr().err
        assert err.count('\n') == 1 and err.startswith('reproduce: error:')


def test_reproduce_with_the_derivative_on_the_measurement(tmp_path, capsys):
    """Passes if --derivative-on measurement gives fig7's offline RMSEs of that form.

    The RMSEs of metrics.json equal simulate with derivative_on = measurement (exactly) and
    differ from the default form's; an unknown form exits 2 with one line.
    """
    from mrfob_tools.offline.runner import simulate
    from mrfob_tools.offline.scenario import load_scenario, with_derivative_on

    args = ['--out', str(tmp_path), '--scenario', 'fig7', '--no-figures', '--no-couplings']
    assert main([*args, '--derivative-on', 'measurement']) == 0
    rows = {r['controller']: r['rmse'] for r in json.loads(
        (tmp_path / 'metrics.json').read_text())['metrics'] if r['window'] == 'all'}
    sc = with_derivative_on(load_scenario('fig7'), 'measurement')
    default = load_scenario('fig7')
    for spec, plain in zip(sc.controllers, default.controllers, strict=True):
        rmse = float(np.sqrt(np.mean(simulate(sc.plant, spec.params, sc.reference).tau_err**2)))
        assert rows[spec.label] == rmse
        other = simulate(default.plant, plain.params, default.reference).tau_err
        assert abs(rmse - float(np.sqrt(np.mean(other**2)))) > 1e-3
    capsys.readouterr()
    try:
        code = main([*args, '--derivative-on', 'tau_e'])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.count('\n') == 1 and "invalid choice: 'tau_e'" in err
