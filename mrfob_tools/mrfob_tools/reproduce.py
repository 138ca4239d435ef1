"""``reproduce --out DIR [--scenario NAME ...] [--derivative-on FORM]``: the offline scenarios.

Writes into DIR: ``metrics.md`` and ``metrics.json`` (RMSE of tau_err next to the paper's value
where it gives one, steady-state error, overshoot, settling time, min eps_frc; and, for
scenarios listing ``compare_couplings``, the RMSE of tau_e between each split coupling and the
monolithic RK4), plus one PNG per scenario (Figs. 4, 5, 7). Prints the metrics table.
E_env [J] is the energy the spring put into the environment over the window,
int max(tau_e q', 0) dt (:func:`mrfob_tools.metrics.energy_in`).
``--derivative-on measurement`` puts every PD's derivative on -tau_e instead of on tau_err
(:mod:`mrfob_control.core.pd`; default: each scenario file's, ``error``).
Exit status: 0 on success, 2 on bad arguments.
"""

from __future__ import annotations

import math
from pathlib import Path
import sys
import time

import numpy as np

from mrfob_control.core.pd import DERIVATIVE_ON
from mrfob_tools import metrics as m
from mrfob_tools.cli import CommandParser, format_number, to_json
from mrfob_tools.offline.scenario import (
    Scenario,
    available_scenarios,
    load_scenario,
    run_scenario,
    with_derivative_on,
)

__all__ = ['coupling_rows', 'main', 'metric_rows']


def _finite_mean(values) -> float | None:
    arr = np.asarray(values, dtype=float)
    arr = arr[np.isfinite(arr)]
    return float(np.mean(arr)) if arr.size else None


def metric_rows(scenario: Scenario, results) -> list[dict]:
    """Return one metrics row per controller and window of ``scenario``."""
    cfg = scenario.metrics
    windows = [{'name': 'all', 't0': -math.inf, 't1': math.inf}]
    if cfg.get('windows'):
        windows += list(cfg['windows'])
    rows = []
    for spec, r in zip(scenario.controllers, results, strict=True):
        for w in windows:
            mask = m.window(r.t, float(w['t0']), float(w['t1']))
            t, ref, y = r.t[mask], r.tau_ref[mask], r.tau_e[mask]
            row = {'scenario': scenario.name, 'controller': spec.label, 'window': w['name'],
                   'rmse': m.rmse(r.tau_err[mask]),
                   'paper_rmse': spec.paper_rmse if w['name'] == 'all' else None,
                   'min_eps': m.min_eps(r.eps_frc[mask]),
                   'E_env': m.energy_in(t, y, r.q_dot[mask])}
            if cfg.get('step', False):
                md = float(cfg.get('min_segment', 0.0))
                sse = m.steady_state_error(t, ref, y, float(cfg.get('steady_fraction', 0.2)), md)
                ovs = m.overshoot(t, ref, y, md)
                st = m.settling_time(t, ref, y, float(cfg.get('settle_band', 0.05)), md)
                row.update({'sse': _finite_mean(np.abs(sse)), 'overshoot': _finite_mean(ovs),
                            'settling': _finite_mean(st),
                            'settled': f'{int(np.sum(np.isfinite(st)))}/{st.size}'})
            rows.append(row)
    return rows


def coupling_rows(scenario: Scenario, results) -> list[dict]:
    """Return the RMSE of tau_e [N m] of each listed split coupling against ``results``."""
    rows = []
    for coupling in scenario.compare_couplings:
        split = run_scenario(scenario, coupling=coupling)
        for spec, ref, r in zip(scenario.controllers, results, split, strict=True):
            rows.append({'scenario': scenario.name, 'controller': spec.label,
                         'coupling': coupling, 'rmse_tau_e': m.rmse(r.tau_e, ref.tau_e),
                         'max_abs_diff_tau_e': float(np.max(np.abs(r.tau_e - ref.tau_e)))})
    return rows


def _markdown(rows: list[dict], crows: list[dict]) -> str:
    head = ('| scenario | controller | window | RMSE tau_err [N m] | paper RMSE [N m] | '
            'steady-state err [N m] | overshoot [%] | settling [s] | settled | '
            'min eps_frc [J] | E_env [J] |')
    lines = [head, '|' + '---|' * 11]
    cell = format_number
    for r in rows:
        lines.append('| ' + ' | '.join([
            r['scenario'], r['controller'], r['window'], cell(r['rmse'], '.4f'),
            cell(r['paper_rmse'], '.3f'), cell(r.get('sse'), '.4f'),
            cell(r.get('overshoot'), '.1f'), cell(r.get('settling'), '.3f'),
            cell(r.get('settled')), cell(r['min_eps'], '.4g'), cell(r['E_env'], '.4g')]) + ' |')
    if crows:
        lines += ['', '| scenario | controller | coupling | RMSE tau_e vs monolithic [N m] | '
                  'max abs diff [N m] |', '|' + '---|' * 5]
        for r in crows:
            lines.append(f"| {r['scenario']} | {r['controller']} | {r['coupling']} | "
                         f"{r['rmse_tau_e']:.3e} | {r['max_abs_diff_tau_e']:.3e} |")
    return '\n'.join(lines) + '\n'


def _figure(scenario: Scenario, results, out: Path) -> Path | None:
    from mrfob_tools import figures

    path = out / f'{scenario.name}.png'
    if scenario.figure == 'fig4':
        return figures.plot_fig4(results[0], path, scenario.title)
    if scenario.figure == 'fig5':
        return figures.plot_fig5(results, path, scenario.title)
    if scenario.figure == 'fig7':
        env = scenario.plant.environment
        labels = [f'J_e = {p.J_e:g}, k_e = {p.k_e:g}, d_e = {p.damping:.3g}'
                  for p in env.params]
        return figures.plot_fig7(results, path, env.times[1:], labels, scenario.title)
    return None


def main(argv: list[str] | None = None) -> int:
    """Run the scenarios and write the metrics and figures; return the exit status."""
    names = available_scenarios()
    parser = CommandParser(prog='reproduce', description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True, type=Path,
                        help='output folder for metrics.md, metrics.json and PNG figures')
    parser.add_argument('--scenario', action='append', metavar='NAME',
                        help=f'scenario to run (repeatable; default all: {", ".join(names)})')
    parser.add_argument('--derivative-on', choices=DERIVATIVE_ON, default=None,
                        help='what every PD derivative acts on: error (tau_ref - tau_e) or '
                        "measurement (-tau_e); default: each scenario file's (error)")
    parser.add_argument('--no-figures', action='store_true', help='skip the PNG figures')
    parser.add_argument('--no-couplings', action='store_true',
                        help='skip the split-coupling comparison')
    args = parser.parse_args(argv)
    selected = args.scenario or names
    unknown = [s for s in selected if s not in names]
    if unknown:
        parser.error(f'unknown scenario(s) {", ".join(unknown)} (available: {", ".join(names)})')
    if args.out.exists() and not args.out.is_dir():
        parser.error(f'--out {args.out} exists and is not a folder')
    try:
        scenarios = [with_derivative_on(load_scenario(s), args.derivative_on) for s in selected]
    except ValueError as exc:
        parser.error(str(exc))
    args.out.mkdir(parents=True, exist_ok=True)
    rows, crows, figs = [], [], []
    t0 = time.perf_counter()
    for sc in scenarios:
        results = run_scenario(sc)
        rows += metric_rows(sc, results)
        if not args.no_couplings:
            crows += coupling_rows(sc, results)
        if not args.no_figures:
            fig = _figure(sc, results, args.out)
            if fig is not None:
                figs.append(str(fig))
    table = _markdown(rows, crows)
    (args.out / 'metrics.md').write_text(table, encoding='utf-8')
    payload = {'metrics': rows, 'couplings': crows, 'figures': figs,
               'runtime_s': time.perf_counter() - t0}
    (args.out / 'metrics.json').write_text(to_json(payload) + '\n', encoding='utf-8')
    sys.stdout.write(table)
    return 0


if __name__ == '__main__':
    sys.exit(main())
