"""``ros2 run mrfob_tools close_loop --out DIR``: identify, tune, and check on Fig. 7, in one go.

1. the identification protocol through the nodes, recorded (:mod:`mrfob_tools.identification.
   protocol`; the simulated actuator from ``--actuator-params``, default Table I validation),
   or a recording of it made before (``--bag``, from ``experiment --protocol identification``:
   the truth of step 4 is then the actuator of the ``protocol.yaml`` beside the bag, unless
   ``--actuator-params`` names one);
2. ``identify`` on that bag -> ``DIR/identification/friction.yaml``;
3. ``tune`` for it on Fig. 7 -> ``DIR/tune/controller.yaml``;
4. the Fig. 7 protocol on the *true* simulated actuator (the one of step 1, not the identified
   model) with the tuned setting and with the paper's (J_r = 1.1 J_m, f_r = f_m, omega_q =
   2 pi 20 rad/s, from the identified J_m and f_m): offline by default, or through the four
   nodes in lockstep (``--fig7 nodes``);
5. ``DIR/report.md``: both side by side (whole run and per environment) and a figure.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import dataclasses
import math
from pathlib import Path
import sys

import numpy as np

__all__ = ['close_loop', 'main', 'recorded_truth']

WINDOWS = (('soft', 0.0, 15.0), ('stiff', 15.0, 30.0))


def _fig7_truth(actuator_params: dict | None):
    """Fig. 7 with the friction and J_m of the simulated actuator (the truth)."""
    from mrfob_control.core.friction import friction_from_preset
    from mrfob_sim.schemas import FRICTION_OVERRIDES
    from mrfob_tools.offline.scenario import load_scenario

    sc = load_scenario('fig7')
    p = actuator_params or {}
    friction = friction_from_preset(p.get('friction_model', 'stribeck'),
                                    p.get('friction_preset', 'validation'),
                                    **{n: p[f'friction.{n}'] for n in FRICTION_OVERRIDES
                                       if f'friction.{n}' in p})
    actuator = dataclasses.replace(sc.plant.actuator, J_m=p.get('J_m', sc.plant.actuator.J_m))
    plant = dataclasses.replace(sc.plant, friction=friction, actuator=actuator,
                                coupling='split_extrapolate')
    return dataclasses.replace(sc, plant=plant)


def _metrics(t, r, y) -> dict:
    from mrfob_tools import metrics as m

    out = {}
    for name, t0, t1 in (('whole', 0.0, math.inf), *WINDOWS):
        w = (t >= t0) & (t < t1)
        ess = m.steady_state_error(t[w], r[w], y[w], 0.2, min_duration=0.1)
        os = m.overshoot(t[w], r[w], y[w], min_duration=0.1)
        out[name] = {'rmse': m.rmse(r[w], y[w]), 'static_error': float(np.mean(np.abs(ess))),
                     'overshoot': float(np.nanmean(os))}
    return out


def close_loop(out: Path, *, actuator_params: dict | None = None, compressed: bool = False,
               protocol_rate_hz: float = 2000.0, grid=None, fig7: str = 'offline',
               log: Callable[[str], None] = print, bag: Path | None = None) -> Path:
    """Run steps 1-5 of the module docstring; return the path of report.md.

    ``bag``: the identification protocol recorded before, instead of step 1 (``compressed``
    and ``protocol_rate_hz`` are then unused).
    """
    from mrfob_control.core.compensation import ControllerParams
    from mrfob_tools.identification import COMPRESSED, ExcitationParams, identify_bags
    from mrfob_tools.identification import write_outputs as write_identification
    from mrfob_tools.identification.protocol import run_protocol
    from mrfob_tools.offline.runner import simulate
    from mrfob_tools.offline.scenario import ControllerSpec
    from mrfob_tools.tuning import build_problem, controller_parameters, tune
    from mrfob_tools.tuning import write_outputs as write_tune

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if bag is None:
        log('1/4 identification protocol through the nodes')
        bag = run_protocol(out / 'protocol', excitation=COMPRESSED if compressed
                           else ExcitationParams(), actuator_params=actuator_params,
                           rate_hz=protocol_rate_hz, log=log)
    else:
        log(f'1/4 identification protocol: recorded before, {bag}')
    log('2/4 identify')
    ident = identify_bags([bag])
    write_identification(ident, out / 'identification')
    log('3/4 tune on Fig. 7')
    problem = build_problem(out / 'identification' / 'friction.yaml', grid=grid)
    result = tune(problem, progress=False, log=log)
    write_tune(result, out / 'tune')
    log(f'4/4 Fig. 7 on the true actuator ({fig7})')
    sc = _fig7_truth(actuator_params)
    runs = {}
    for label, row in (('tuned', result.chosen), ('paper', result.paper)):
        values = controller_parameters(result, row)
        params = ControllerParams(compensation='mrfob', pd=problem.pd, model=problem.model,
                                  J_r=values['J_r'], f_r=values['f_r'],
                                  omega_q=values['omega_q'])
        if fig7 == 'nodes':
            from mrfob_tools.stack import run_stack

            # The nodes take the friction from the actuator's parameters, not from the plant.
            r = run_stack(sc, ControllerSpec(label, params), timeout=1800.0,
                          actuator_overrides={'lockstep_timeout': 60.0,
                                              **(actuator_params or {})})
        else:
            r = simulate(sc.plant, params, sc.reference)
        runs[label] = (values, r, _metrics(r.t, r.tau_ref, r.tau_e))
    step = 0.4  # Fig. 7: the square wave's steps, 0.4 N m
    lines = ['# Identify -> tune -> Fig. 7, closed in one command', '',
             f'Simulated actuator (the truth): {actuator_params or "Table I validation"}.',
             f'Identified ({ident.cv.chosen}): ' + ', '.join(
                 f'{n} = {ident.chosen[n]:.5g}' for n in ident.chosen.names) + '.',
             f'Tuned over {result.n_simulated} settings: see `tune/report.md`.', '',
             f'Fig. 7 on the true actuator ({fig7}), objective RMSE + |static error| + '
             f'overshoot x {step:g} N m:', '',
             '| setting | J_r [kg m^2] | f_r [N m s/rad] | omega_q [rad/s] | window | RMSE '
             '[N m] | static error [N m] | overshoot [%] | objective [N m] |',
             '|' + '---|' * 9]
    for label, (values, _, met) in runs.items():
        for window, v in met.items():
            obj = v['rmse'] + v['static_error'] + v['overshoot'] / 100.0 * step
            lines.append(f'| {label} | {values["J_r"]:.5g} | {values["f_r"]:.4g} | '
                         f'{values["omega_q"]:.4g} | {window} | {v["rmse"]:.5g} | '
                         f'{v["static_error"]:.4g} | {v["overshoot"]:.3g} | {obj:.5g} |')
    lines += ['', '![Fig. 7, tuned and paper](fig7_tuned_vs_paper.png)', '']
    _figure(runs, out / 'fig7_tuned_vs_paper.png')
    report = out / 'report.md'
    report.write_text('\n'.join(lines), encoding='utf-8')
    return report


def _figure(runs: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(runs), 1, figsize=(12, 2.8 * len(runs)), sharex=True)
    for ax, (label, (values, r, met)) in zip(np.atleast_1d(axes), runs.items(), strict=True):
        ax.plot(r.t, r.tau_ref, 'k--', lw=1, label='tau_ref')
        ax.plot(r.t, r.tau_e, lw=1, label='tau_e')
        ax.axvline(15.0, color='r', ls='--', lw=1)
        ax.set_ylabel('torque [N m]')
        ax.set_title(f'{label}: J_r = {values["J_r"]:.4g}, f_r = {values["f_r"]:.3g}, '
                     f'omega_q = {values["omega_q"]:.4g} rad/s; RMSE '
                     f'{met["whole"]["rmse"]:.4g} N m, overshoot '
                     f'{met["whole"]["overshoot"]:.3g} %', fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc='upper right')
    np.atleast_1d(axes)[-1].set_xlabel('t [s]')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def recorded_truth(bag: Path) -> Path | None:
    """Return the ``protocol.yaml`` beside ``bag``, or None if there is none.

    ``experiment --protocol identification`` writes it; its ``actuator`` is the simulated
    actuator of the run.
    """
    path = Path(bag).parent / 'protocol.yaml'
    return path if path.is_file() else None


def main(argv: Sequence[str] | None = None) -> int:
    """Command line; see the module docstring."""
    from mrfob_tools.identification.errors import IdentificationError
    from mrfob_tools.identification.protocol import load_actuator_params
    from mrfob_tools.tuning.problem import TuneError

    parser = argparse.ArgumentParser(prog='close_loop', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('reports/close_loop'))
    parser.add_argument('--actuator-params', type=Path, default=None, metavar='FILE')
    parser.add_argument('--bag', type=Path, default=None, metavar='DIR',
                        help='an identification protocol recorded before (experiment '
                        '--protocol identification): step 1 is skipped, and the truth is the '
                        'actuator of the protocol.yaml beside it unless --actuator-params')
    parser.add_argument('--compressed', action='store_true',
                        help='short identification protocol (and 1 kHz)')
    parser.add_argument('--fig7', choices=('offline', 'nodes'), default='offline')
    args = parser.parse_args(argv)
    try:
        truth = args.actuator_params or (recorded_truth(args.bag) if args.bag else None)
        params = load_actuator_params(truth) if truth else None
        if args.bag and truth:
            print(f'close_loop: the truth is the actuator of {truth}', file=sys.stderr)
        report = close_loop(args.out, actuator_params=params, compressed=args.compressed,
                            protocol_rate_hz=1000.0 if args.compressed else 2000.0,
                            fig7=args.fig7, bag=args.bag,
                            log=lambda m: print(m, file=sys.stderr, flush=True))
    except (IdentificationError, TuneError) as exc:
        print(f'close_loop: error: {exc}', file=sys.stderr)
        return 2
    print(report.read_text(encoding='utf-8'))
    return 0


if __name__ == '__main__':
    sys.exit(main())
