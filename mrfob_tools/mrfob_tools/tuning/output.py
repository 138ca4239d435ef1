"""What ``tune`` writes: controller.yaml, report.md, tune.json, pareto.png (moved into place).

``controller.yaml`` is a params file the controller node takes as it is (``ros2 run
mrfob_control controller --ros-args --params-file controller.yaml``): mode mrfob, the chosen
J_r, f_r, omega_q, the protocol's PD gains, the identified nominal J_m and k (read-only, for
the passivity guard), the identified eq. (21) model and the rate the sweep assumed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import shutil
import tempfile

import numpy as np

from mrfob_tools.tuning.kernel import METRICS
from mrfob_tools.tuning.tune import TuneResult

__all__ = ['controller_parameters', 'write_outputs']


def _num(x: float) -> float:
    return float(f'{x:.6g}')


def controller_parameters(result: TuneResult, row: int | None = None) -> dict:
    """Return the controller node's parameters for a setting (default: the chosen one)."""
    p = result.problem
    J_r, f_r, wq = result.settings[result.chosen if row is None else row]
    m = p.model
    # J_r, f_r, omega_q exactly as simulated and checked (rounding could cross a bound).
    return {'mode': 'mrfob', 'rate_hz': _num(1.0 / p.period), 'J_r': float(J_r),
            'f_r': float(f_r), 'omega_q': float(wq), 'P': _num(p.pd.P), 'D': _num(p.pd.D),
            'omega_d': _num(p.pd.omega_d), 'J_m': _num(p.J_m), 'k': _num(p.k),
            'model.f_m': _num(m.f_m), 'model.f_c': _num(m.f_c), 'model.f_s': _num(m.f_s),
            'model.v_s': _num(m.v_s)}


def _yaml(result: TuneResult) -> str:
    lines = ['# Written by `ros2 run mrfob_tools tune`: the chosen MR-FOB setting (see '
             'report.md).',
             f'# passivity margin {result.admissible.margin[result.chosen]:.3g}; objective '
             f'{result.objective[result.chosen]:.5g} N m on {result.problem.protocol}.',
             'controller:', '  ros__parameters:']
    for key, value in controller_parameters(result).items():
        lines.append(f'    {key}: {value if isinstance(value, str) else repr(value)}')
    return '\n'.join(lines) + '\n'


def _row(result: TuneResult, i: int, label: str = '') -> str:
    J_r, f_r, wq = result.settings[i]
    m = result.metrics[i]
    return (f'| {label} | {J_r:.4g} ({J_r / result.problem.J_m:.3g} J_m) | {f_r:.4g} | '
            f'{wq:.4g} ({wq / (2 * math.pi):.3g} Hz) | {result.admissible.margin[i]:.3g} | '
            f'{m[0]:.5g} | {m[1]:.4g} | {m[2]:.3g} | {result.objective[i]:.5g} |')


def _report(result: TuneResult) -> str:
    p = result.problem
    head = ('| | J_r [kg m^2] | f_r [N m s/rad] | omega_q [rad/s] | passivity margin | '
            'RMSE [N m] | static error [N m] | overshoot [%] | objective [N m] |')
    sep = '|' + '---|' * 9
    n = result.settings.shape[0]
    per = result.seconds_sweep / max(result.n_simulated, 1)
    front = np.flatnonzero(result.front)
    front = front[np.argsort(result.objective[front])]
    lines = [
        '# MR-FOB tuning', '',
        f'Protocol `{p.protocol}` ({p.plant.duration:g} s), environment {p.environment}, '
        f'controller at {1 / p.period:g} Hz; plant: the identified actuator (J_m = '
        f'{p.plant.actuator.J_m:.5g} kg m^2, {type(p.plant.friction).__name__}); passivity '
        f'checks with nominal J_m = {p.J_m:.5g} kg m^2, k = {p.k:g} N m/rad.', '',
        f"{n} settings ({p.grid.size} of the grid and the paper's); {result.n_simulated} "
        f"pass the guard's continuous and sampled-data checks with margin m = {p.margin:g} "
        f'(J_r in [(1 + m) J_lo, J_hi / (1 + m)]) and were simulated in '
        f'{result.seconds_sweep:.1f} s ({1e3 * per:.1f} ms per setting'
        + (f', Dask at {result.scheduler}' if result.scheduler else ', this machine')
        + f'); passivity intervals {result.seconds_passivity:.1f} s.', '',
        'Objective: RMSE + mean |static error| + mean overshoot x mean step size (N m).', '',
        "## Chosen and the paper's setting", '', head, sep,
        _row(result, result.chosen, '**chosen**'),
        _row(result, result.paper, 'paper (J_r = 1.1 J_m, f_r = f_m, 20 Hz)'), '',
        f'Guard on the chosen setting: continuous {"passive" if result.guard[0] else "NOT"} '
        f'({result.guard[1]}); sampled {"passive" if result.guard[2] else "NOT"} '
        f'({result.guard[3]}).', '',
        f'## Pareto front ({front.size} settings: none better in RMSE, static error, '
        'overshoot and margin at once; by objective)', '', head, sep,
        *[_row(result, i) for i in front[:40]],
        *([f'| ... {front.size - 40} more in tune.json | | | | | | | | |']
          if front.size > 40 else []), '',
        '![Pareto front](pareto.png)', '']
    return '\n'.join(lines)


def _figure(result: TuneResult, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    kept = result.admissible.kept
    margin = result.admissible.margin
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4), sharex=True)
    for ax, col, label in zip(axes, (0, 1, 2), ('RMSE tau_err [N m]', 'mean |static error| '
                                                '[N m]', 'mean overshoot [%]'), strict=True):
        ax.plot(margin[kept], result.metrics[kept, col], '.', color='0.75', ms=4,
                label='kept settings')
        f = result.front
        ax.plot(margin[f], result.metrics[f, col], 'o', color='C0', ms=4, label='Pareto front')
        ax.plot(margin[result.paper], result.metrics[result.paper, col], 's', color='C3', ms=8,
                label='paper: J_r = 1.1 J_m, f_r = f_m')
        ax.plot(margin[result.chosen], result.metrics[result.chosen, col], '*', color='C2',
                ms=14, label='chosen (smallest objective)')
        ax.set_xscale('log')
        ax.set_xlabel('passivity margin min(J_r / J_lo, J_hi / J_r) - 1')
        ax.set_ylabel(label)
        ax.grid(True, which='both', alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f'MR-FOB sweep on {result.problem.protocol}: {result.n_simulated} settings')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _json(result: TuneResult) -> dict:
    def clean(x):
        return [None if not math.isfinite(v) else float(v) for v in x]

    return {'chosen': controller_parameters(result), 'paper': controller_parameters(
        result, result.paper), 'metrics': list(METRICS),
        'settings': {'J_r': clean(result.settings[:, 0]), 'f_r': clean(result.settings[:, 1]),
                     'omega_q': clean(result.settings[:, 2]),
                     'margin': clean(result.admissible.margin),
                     'kept': result.admissible.kept.tolist(), 'front': result.front.tolist(),
                     'objective': clean(result.objective),
                     **{name: clean(result.metrics[:, i]) for i, name in enumerate(METRICS)}},
        'chosen_row': result.chosen, 'paper_row': result.paper,
        'seconds_sweep': result.seconds_sweep, 'seconds_passivity': result.seconds_passivity,
        'scheduler': result.scheduler}


def write_outputs(result: TuneResult, out: Path | str, *, figure: bool = True) -> None:
    """Write controller.yaml, report.md, tune.json (and pareto.png) into ``out``."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', suffix='.partial', dir=out.parent))
    try:
        (tmp / 'controller.yaml').write_text(_yaml(result), encoding='utf-8')
        (tmp / 'report.md').write_text(_report(result), encoding='utf-8')
        (tmp / 'tune.json').write_text(json.dumps(_json(result), indent=1, allow_nan=False)
                                       + '\n', encoding='utf-8')
        if figure:
            _figure(result, tmp / 'pareto.png')
        out.mkdir(exist_ok=True)
        for f in sorted(tmp.iterdir()):
            f.replace(out / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
