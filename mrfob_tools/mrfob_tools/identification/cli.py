"""``ros2 run mrfob_tools identify BAG... --out DIR``: J_m and friction from recorded runs.

Reads the actuator states of the bags (theta, theta', the applied tau_m, tau_e; never the
simulation ground truth), fits viscous, Coulomb + viscous, Stribeck (eq. 21) and LuGre (eq. 18)
models with J_m, chooses one by its error on held-out stretches of the data and writes
``DIR/friction.yaml`` (a params file for the controller and the simulated actuator),
``DIR/report.md`` (table with uncertainties, held-out errors), ``DIR/identification.json``
and the figures ``friction_velocity.png``, ``residuals.png`` (:mod:`.output`). The method:
:mod:`mrfob_tools.identification.identify`.

Exit status: 0; 2 with one line on stderr for bad input (not a bag, no actuator states, too
short, saturated, not enough motion) or bad arguments; nothing is written then.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import math
from pathlib import Path
import sys

from mrfob_tools.cli import attempt
from mrfob_tools.identification.errors import IdentificationError
from mrfob_tools.identification.selection import MODELS
from mrfob_tools.identification.signals import DEFAULT_V_MIN, DEFAULT_WINDOW, VELOCITIES

__all__ = ['main']


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # noqa: D102 (argparse API)
        self.exit(2, f'{self.prog}: error: {message}\n')


def _positive(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0.0):
        msg = f'{text} must be a number > 0'
        raise argparse.ArgumentTypeError(msg)
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """Identify, write the outputs, print the chosen parameters; see the module docstring."""
    p = _Parser(prog='identify', description='Identify J_m and the friction of an actuator '
                'from recorded bags (the identification protocol: experiment --protocol '
                'identification).')
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag directories (or .mcap files)')
    p.add_argument('--out', type=Path, default=None, metavar='DIR',
                   help='output folder (default: <first BAG>_identification)')
    p.add_argument('--window', type=_positive, default=DEFAULT_WINDOW,
                   help=f'Savitzky-Golay window [s] (default {DEFAULT_WINDOW:g})')
    p.add_argument('--v-min', type=_positive, default=DEFAULT_V_MIN,
                   help=f'slowest speed for the static models [rad/s] (default '
                   f'{DEFAULT_V_MIN:g}; raised to 2.5 x the velocity noise)')
    p.add_argument('--velocity', choices=VELOCITIES, default='theta_dot',
                   help="theta' and theta'' from the recorded theta' (default) or from theta")
    p.add_argument('--models', nargs='+', choices=MODELS, default=list(MODELS),
                   help='models to fit (default: all)')
    p.add_argument('--folds', type=int, default=5, help='cross-validation folds (default 5)')
    p.add_argument('--no-figures', dest='figures', action='store_false',
                   help='skip the PNG figures')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    opts = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    if opts.folds < 2:
        p.error(f'--folds {opts.folds} must be >= 2')
    out = opts.out or Path(opts.bags[0].rstrip('/')).with_name(
        Path(opts.bags[0].rstrip('/')).name + '_identification')

    def log(message: str) -> None:
        if not opts.quiet:
            print(f'identify: {message}', file=sys.stderr, flush=True)

    from mrfob_tools.identification.identify import identify_bags
    from mrfob_tools.identification.output import friction_parameters, write_outputs

    def work():
        result = identify_bags(opts.bags, window=opts.window, v_min=opts.v_min,
                               velocity=opts.velocity, models=tuple(opts.models),
                               n_folds=opts.folds, log=log)
        write_outputs(result, out, figures=opts.figures, log=log)
        return result

    result, status = attempt('identify', work, IdentificationError, 2, writing=str(out))
    if status:
        return status
    fit = result.chosen
    print(f'chosen model: {fit.model} (held-out RMSE {result.cv.mean(fit.model):.4g} N m)')
    for name in fit.names:
        lo, hi = fit.interval(name)
        print(f'  {name:8s} {fit[name]:12.6g}   95 % [{lo:.6g}, {hi:.6g}]')
    for node, values in friction_parameters(fit).items():
        print(f'{node}: ' + ', '.join(f'{k} = {v}' for k, v in values.items()))
    print(f'written to {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
