"""``ros2 run mrfob_tools tune --friction friction.yaml --out DIR``: J_r, f_r, omega_q for it.

    tune --friction FILE --out DIR [--environment soft|stiff|FILE] [--rate_hz 2000]
         [--protocol fig7|FILE] [--J_r_ratio LO HI N] [--f_r_ratio LO HI N]
         [--omega_q_hz LO HI N]
         [--margin 0.05] [--scheduler ADDRESS] [--chunk 100]

Sweeps the grid (default 10 x 10 x 10: J_r / J_m 1.06..3 log, f_r / f_m 0..2, omega_q 5..100 Hz
log, plus the paper's setting) on the offline core, keeps the settings the controller's
passivity guard accepts with the margin, and writes controller.yaml, report.md, tune.json and
pareto.png (:mod:`.output`). ``--scheduler tcp://host:port`` runs the sweep on a Dask cluster.
Exit status 0; 2 with one line for bad input (a file, a NaN, an impossible range).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
import sys

from mrfob_tools.cli import attempt

__all__ = ['main']


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # noqa: D102 (argparse API)
        self.exit(2, f'{self.prog}: error: {message}\n')


def main(argv: Sequence[str] | None = None) -> int:
    """Tune, write the outputs, print the chosen setting; see the module docstring."""
    p = _Parser(prog='tune', description='Sweep the MR-FOB parameters for an identified '
                'actuator; keep the passive ones; choose.')
    p.add_argument('--friction', required=True, type=Path, metavar='FILE',
                   help='friction.yaml written by identify')
    p.add_argument('--out', required=True, type=Path, metavar='DIR', help='output folder')
    p.add_argument('--environment', default=None,
                   help="soft, stiff or a YAML file (default: the protocol's environments)")
    # Options named after a quantity use its parameter's name (--rate_hz, as in
    # `ros2 param set`), with its unit or ratio in the name where it is not the parameter's.
    p.add_argument('--rate_hz', type=float, default=2000.0, help='controller rate [Hz]')
    p.add_argument('--protocol', default='fig7', help='fig7 or a scenario file')
    p.add_argument('--k', type=float, default=58.0,
                   help='series stiffness [N m/rad] (default 58, Table I)')
    p.add_argument('--J_r_ratio', dest='J_r', nargs=3, metavar=('LO', 'HI', 'N'), default=None,
                   help='J_r / J_m range, log-spaced (default 1.06 3 10)')
    p.add_argument('--f_r_ratio', dest='f_r', nargs=3, metavar=('LO', 'HI', 'N'), default=None,
                   help='f_r / f_m range, linear (default 0 2 10)')
    p.add_argument('--omega_q_hz', dest='omega_q', nargs=3, metavar=('LO', 'HI', 'N'),
                   default=None, help='omega_q / (2 pi) range [Hz], log-spaced (default 5 100 '
                   '10; the parameter omega_q itself is in rad/s)')
    p.add_argument('--margin', type=float, default=0.05,
                   help='passivity margin m (default 0.05: J_r >= 1.05 x the smallest)')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='Dask scheduler address (tcp://host:port); default: this machine')
    p.add_argument('--chunk', type=int, default=100, help='settings per task (default 100)')
    p.add_argument('--no-figure', dest='figure', action='store_false')
    p.add_argument('--quiet', action='store_true', help='no progress bar or messages')
    opts = p.parse_args(sys.argv[1:] if argv is None else list(argv))

    def log(message: str) -> None:
        if not opts.quiet:
            print(f'tune: {message}', file=sys.stderr, flush=True)

    from mrfob_tools.tuning.output import controller_parameters, write_outputs
    from mrfob_tools.tuning.problem import build_problem, parse_range, SweepGrid, TuneError
    from mrfob_tools.tuning.tune import tune

    def work():
        ranges = {}
        for flag, dest, field in (('J_r_ratio', 'J_r', 'J_r'), ('f_r_ratio', 'f_r', 'f_r'),
                                  ('omega_q_hz', 'omega_q', 'omega_q_hz')):
            if getattr(opts, dest) is not None:
                ranges[field] = parse_range(getattr(opts, dest), flag)
        if opts.chunk < 1:
            msg = f'--chunk {opts.chunk} must be >= 1'
            raise TuneError(msg)
        problem = build_problem(opts.friction, environment=opts.environment,
                                protocol=opts.protocol, rate_hz=opts.rate_hz, k=opts.k,
                                grid=SweepGrid(**ranges), margin=opts.margin)
        result = tune(problem, scheduler=opts.scheduler, chunk=opts.chunk,
                      progress=not opts.quiet, log=log)
        write_outputs(result, opts.out, figure=opts.figure)
        return result

    result, status = attempt('tune', work, TuneError, 2)
    if status:
        return status
    chosen = controller_parameters(result)
    print(f'chosen: J_r = {chosen["J_r"]} kg m^2, f_r = {chosen["f_r"]} N m s/rad, '
          f'omega_q = {chosen["omega_q"]} rad/s (margin '
          f'{result.admissible.margin[result.chosen]:.3g}, objective '
          f"{result.objective[result.chosen]:.5g} N m; paper's setting "
          f'{result.objective[result.paper]:.5g} N m)')
    print(f'{result.n_simulated} settings simulated in {result.seconds_sweep:.1f} s; '
          f'written to {opts.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
