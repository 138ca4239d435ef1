"""What ``identify`` writes: friction.yaml (params file), report.md, identification.json, figures.

``friction.yaml`` is a ROS params file that the nodes take as it is:

- ``controller``: ``J_m`` (the nominal inertia the passivity guard checks J_r against) and
  ``model.f_c``, ``model.f_s``, ``model.v_s``, ``model.f_m`` (eq. 21 for the model-based
  compensation): the static part of the chosen model (Coulomb + viscous: f_s = f_c; viscous:
  f_c = f_s = 0; v_s is then irrelevant and set to 1 rad/s);
- ``actuator``: ``friction_model``, ``friction_preset``, ``friction.*`` and ``J_m`` so that
  the simulator reproduces the identified actuator (Coulomb + viscous and viscous as eq. 21
  with f_s = f_c; LuGre with the ``simulation`` preset, every value overridden).

Everything is written into a temporary sibling folder and moved into place at the end, so a
failure leaves no half-written output (as ``analyze`` does).
"""

from __future__ import annotations

from collections.abc import Callable
import json
import math
from pathlib import Path
import shutil
import tempfile

import numpy as np

from mrfob_tools.identification.fit import FitResult, UNITS
from mrfob_tools.identification.identify import Identification
from mrfob_tools.identification.selection import MODELS, predict
from mrfob_tools.identification.static_models import friction_static

__all__ = ['friction_parameters', 'write_outputs']

LABELS = {'viscous': 'viscous', 'coulomb_viscous': 'Coulomb + viscous',
          'stribeck': 'Stribeck, eq. (21)', 'lugre': 'LuGre, eq. (18)'}


def _num(x: float) -> float:
    return float(f'{x:.6g}')


def friction_parameters(fit: FitResult) -> dict[str, dict]:
    """Return {node: {parameter: value}} of friction.yaml for a fitted model."""
    f_m = fit['f_m']
    f_c = fit.get('f_c')
    f_s = fit.get('f_s', f_c)
    v_s = fit.get('v_s', 1.0)
    controller = {'J_m': _num(fit['J_m']), 'model.f_m': _num(f_m), 'model.f_c': _num(f_c),
                  'model.f_s': _num(f_s), 'model.v_s': _num(v_s)}
    actuator = {'J_m': _num(fit['J_m'])}
    if fit.model == 'lugre':
        actuator.update({'friction_model': 'lugre', 'friction_preset': 'simulation',
                         'friction.sigma_0': _num(fit['sigma_0']),
                         'friction.sigma_1': _num(fit['sigma_1'])})
    else:
        actuator.update({'friction_model': 'stribeck', 'friction_preset': 'validation'})
    actuator.update({'friction.f_m': _num(f_m), 'friction.f_c': _num(f_c),
                     'friction.f_s': _num(f_s), 'friction.v_s': _num(v_s)})
    return {'controller': controller, 'actuator': actuator}


def _yaml(result: Identification) -> str:
    fit = result.chosen
    lo, hi = fit.interval('J_m')
    lines = ['# Identified by `ros2 run mrfob_tools identify` from:',
             *(f'#   {s}' for s in result.sources),
             f'# chosen model: {LABELS[fit.model]} (smallest held-out error within one standard',
             '# error of the best; see report.md). J_m 95 % interval: '
             f'[{lo:.5g}, {hi:.5g}] kg m^2.',
             '# controller: nominal J_m for the passivity guard, eq. (21) for mode: model.',
             '# actuator: the simulator reproducing the identified actuator.']
    for node, values in friction_parameters(fit).items():
        lines += [f'{node}:', '  ros__parameters:']
        for key, value in values.items():
            name = key.split('.')[-1]
            unit = f'  # [{UNITS[name]}]' if name in UNITS else ''
            text = value if isinstance(value, str) else repr(value)
            lines.append(f'    {key}: {text}{unit}')
    return '\n'.join(lines) + '\n'


def _fmt(fit: FitResult, name: str) -> str:
    lo, hi = fit.interval(name)
    return f'{fit[name]:.5g} ± {fit.se(name):.2g} [{lo:.5g}, {hi:.5g}]'


def _report(result: Identification, figures: dict[str, str]) -> str:
    cv, ds = result.cv, result.dataset
    lines = ['# Identification of J_m and friction', '',
             'Sources: ' + ', '.join(f'`{s}`' for s in result.sources), '',
             '## Signal processing', '',
             "| record | T [s] | kernel [samples] | cut-off [Hz] | theta' from | noise of "
             "theta' [rad/s] | noise of theta'' [rad/s^2] | v_min [rad/s] |",
             '|---|---|---|---|---|---|---|---|']
    for s in result.signals:
        lines.append(f'| `{Path(s.source).name}` | {s.period:.6g} | {s.kernel.size} | '
                     f'{s.cutoff_hz:.3g} | {s.velocity} | {s.sigma_v:.2g} | {s.sigma_a:.2g} | '
                     f'{s.v_min:.3g} |')
    lines += ['', f'{ds.size} fit samples, {int(np.count_nonzero(ds.moving))} of them moving '
              f"(|theta'| >= v_min, no reversal in the filter window); {ds.n_folds} folds of "
              'blocks for the held-out errors.', '',
              '## Models', '',
              'Estimate ± standard error [95 % interval]. RMSE of tau_m - tau_e [N m]: '
              'training (static models on moving samples, LuGre on all), held-out (mean ± '
              'standard error over the folds, moving samples of the held-out blocks; all '
              'held-out samples in brackets).', '']
    names = [n for n in ('J_m', 'f_c', 'f_s', 'v_s', 'f_m', 'sigma_0', 'sigma_1', 'tau_0')
             if any(n in f.names for f in result.fits.values())]
    models = [m for m in MODELS if m in result.fits]
    head = ['', 'unit', *[LABELS[m] + (' **(chosen)**' if m == cv.chosen else '')
                          for m in models]]
    lines += ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for n in names:
        cells = [n, UNITS[n], *[_fmt(result.fits[m], n) if n in result.fits[m].names else '—'
                                for m in models]]
        lines.append('| ' + ' | '.join(cells) + ' |')
    lines.append('| training RMSE | N m | ' + ' | '.join(
        f'{result.fits[m].rmse:.4g}' for m in models) + ' |')
    lines.append('| held-out RMSE | N m | ' + ' | '.join(
        f'{cv.mean(m):.4g} ± {cv.se(m):.2g} ({float(np.mean(cv.fold_rmse_all[m])):.4g})'
        for m in models) + ' |')
    lines += ['', f'Chosen: **{LABELS[cv.chosen]}**, the simplest model whose held-out RMSE is '
              'within one standard error of the best. The intervals describe the measurement '
              "noise (standard errors inflated by the residuals' autocorrelation time); they "
              'do not cover a bias of the model or of the filtering, which the held-out errors '
              'show instead. tau_0 is a torque offset (sensor, drive), not friction.', '']
    for key, title in (('friction_velocity', 'Friction against velocity'),
                       ('residuals', 'Residuals of the chosen model')):
        if key in figures:
            lines += [f'![{title}]({figures[key]})', '']
    lines += ['Files: `friction.yaml` (params file for the controller and the simulated '
              'actuator), `identification.json`, the figures.', '']
    return '\n'.join(lines)


def _friction_curve(fit: FitResult, v: np.ndarray) -> np.ndarray:
    p = {n: fit[n] for n in fit.names}
    if fit.model == 'lugre':  # steady state of eq. (18): eq. (21)
        return friction_static('stribeck', p, v)
    return friction_static(fit.model, p, v)


def _figures(result: Identification, out: Path) -> dict[str, str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    ds, chosen = result.dataset, result.chosen
    sel = ds.moving
    v = ds.v[sel]
    tau = ds.F[sel] - chosen['J_m'] * ds.a[sel] - chosen['tau_0']  # friction seen in the data
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    dots = {'ms': 2.5, 'alpha': 0.5, 'zorder': 3}
    ax1.plot(v, tau, '.', color='k', label='data (moving samples)', **dots)
    vv = np.linspace(v.min(), v.max(), 2001)
    vv = vv[vv != 0.0]
    hi_abs = float(np.max(np.abs(v)))
    lv = np.geomspace(max(float(np.min(np.abs(v))), 1e-6), hi_abs, 400)
    pos, neg = v > 0, v < 0
    ax2.semilogx(v[pos], tau[pos], '.', color='k', label="data, theta' > 0", **dots)
    ax2.semilogx(-v[neg], -tau[neg], 'x', color='C3', label="data, theta' < 0 (mirrored)",
                 **dots)
    for m, f in result.fits.items():
        style = {'lw': 2.0} if m == result.cv.chosen else {'lw': 1.2, 'ls': '--'}
        ax1.plot(vv, _friction_curve(f, vv), label=LABELS[m], **style)
        ax2.semilogx(lv, _friction_curve(f, lv), label=LABELS[m], **style)
    ax1.set_xlabel("theta' [rad/s]")
    ax1.set_ylabel("tau_frc = tau_m - tau_e - J_m theta'' - tau_0 [N m]")
    ax1.set_title('(a) friction against velocity')
    ax2.set_xlabel("|theta'| [rad/s] (log)")
    ax2.set_ylabel("tau_frc sgn(theta') [N m]")
    ax2.set_title('(b) the Stribeck region, both directions')
    lo = float(np.percentile(np.abs(tau), 1)) - 0.05
    ax2.set_ylim(max(0.0, lo), float(np.percentile(np.abs(tau), 99.5)) * 1.1)
    for ax in (ax1, ax2):
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=8, markerscale=4)
    fig.tight_layout()
    fig.savefig(out / 'friction_velocity.png', dpi=110)
    plt.close(fig)

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(12, 6), gridspec_kw={'height_ratios': [2, 1]})
    allsel = np.ones(ds.size, dtype=bool)
    resid = ds.F - predict(chosen, ds, allsel)
    t = np.array([result.signals[r].t[i] for r, i in zip(ds.record, ds.index, strict=True)])
    ax1.plot(t[~ds.moving], resid[~ds.moving], '.', ms=2, color='0.7',
             label='not moving (reversals, sticking; may lie beyond the axis)')
    ax1.plot(t[ds.moving], resid[ds.moving], '.', ms=2, color='C0', label='moving')
    ax1.set_xlabel('t [s] (records one after the other)' if len(result.signals) > 1
                   else 't [s]')
    span = float(np.percentile(np.abs(resid[ds.moving]), 99.5)) if ds.moving.any() else 0.0
    ax1.set_ylim(-max(10.0 * span, 0.01), max(10.0 * span, 0.01))  # reversals may go beyond
    ax1.set_ylabel('residual [N m]')
    ax1.set_title(f'residual tau_m - tau_e - model, {LABELS[chosen.model]}')
    ax1.grid(True, alpha=0.3)
    ax1.legend(fontsize=8, markerscale=4)
    models = [m for m in MODELS if m in result.fits]
    means = [result.cv.mean(m) for m in models]
    errs = [result.cv.se(m) for m in models]
    ax2.bar([LABELS[m] for m in models], means, yerr=errs, capsize=4,
            color=['C2' if m == result.cv.chosen else 'C7' for m in models])
    ax2.set_yscale('log')
    ax2.set_ylabel('held-out RMSE [N m]')
    ax2.grid(True, axis='y', which='both', alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / 'residuals.png', dpi=110)
    plt.close(fig)
    return {'friction_velocity': 'friction_velocity.png', 'residuals': 'residuals.png'}


def _json(result: Identification) -> dict:
    return {'sources': list(result.sources), 'chosen': result.cv.chosen,
            'fits': {m: f.as_dict() for m, f in result.fits.items()},
            'held_out_rmse': {m: {'folds': result.cv.fold_rmse[m].tolist(),
                                  'mean': result.cv.mean(m), 'se': result.cv.se(m),
                                  'all_samples_mean': float(np.mean(
                                      result.cv.fold_rmse_all[m]))}
                              for m in result.fits},
            'signals': [{'source': s.source, 'period': s.period, 'kernel': int(s.kernel.size),
                         'cutoff_hz': s.cutoff_hz, 'sigma_v': s.sigma_v,
                         'sigma_a': s.sigma_a, 'v_min': s.v_min, 'velocity': s.velocity}
                        for s in result.signals],
            'friction_yaml': friction_parameters(result.chosen)}


def _clean(o):
    """Return ``o`` with non-finite floats as None (valid JSON)."""
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def write_outputs(result: Identification, out: Path | str, *, figures: bool = True,
                  log: Callable[[str], None] | None = None) -> dict[str, Path]:
    """Write friction.yaml, report.md, identification.json (and figures) into ``out``."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', suffix='.partial', dir=out.parent))
    try:
        names = _figures(result, tmp) if figures else {}
        (tmp / 'friction.yaml').write_text(_yaml(result), encoding='utf-8')
        (tmp / 'report.md').write_text(_report(result, names), encoding='utf-8')
        text = json.dumps(_clean(_json(result)), indent=2, allow_nan=False)
        (tmp / 'identification.json').write_text(text + '\n', encoding='utf-8')
        out.mkdir(exist_ok=True)
        files = {}
        for f in sorted(tmp.iterdir()):
            files[f.stem] = f.replace(out / f.name)
        if log:
            log(f'wrote {", ".join(sorted(p.name for p in files.values()))} to {out}')
        return files
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
