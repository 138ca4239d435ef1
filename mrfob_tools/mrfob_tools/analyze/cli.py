"""The ``analyze`` and ``compare`` commands (console entry points)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
import sys

from mrfob_tools.bag import BagError
from mrfob_tools.cli import attempt, CommandParser

from .report import analyze_bag, compare_bags
from .segments import J_M_DEFAULT, K_DEFAULT

__all__ = ['compare_main', 'main']


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument('--out', default=None, metavar='DIR', help='output folder')
    p.add_argument('--recover', action='store_true',
                   help='read the storage files sequentially (truncated bag); automatic '
                        'when metadata.yaml is missing')
    g = p.add_mutually_exclusive_group()
    g.add_argument('--energy', dest='energy', action='store_true', default=None,
                   help='require simulation ground truth (error without it)')
    g.add_argument('--no-energy', dest='energy', action='store_false',
                   help='omit the energy metrics')
    p.add_argument('--J_m', '--J-m', dest='J_m', type=float, default=J_M_DEFAULT,
                   help=f'actuator inertia J_m for the passivity verdict [kg m^2] '
                        f'(default {J_M_DEFAULT}, Table I)')
    p.add_argument('--k', type=float, default=K_DEFAULT,
                   help=f'series stiffness k for the passivity verdict [N m/rad] '
                        f'(default {K_DEFAULT}, Table I)')
    p.add_argument('--merge', type=float, default=0.02,
                   help='change points closer than this form one boundary [s] (default 0.02)')
    p.add_argument('--min-step', type=float, default=0.05,
                   help='shortest reference step for the step metrics [s] (default 0.05)')
    p.add_argument('--no-figures', dest='figures', action='store_false',
                   help='skip the PNG figures')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')


def _kwargs(opts) -> dict:
    return {'recover': opts.recover, 'energy': opts.energy, 'J_m': opts.J_m, 'k': opts.k,
            'merge': opts.merge, 'min_step': opts.min_step, 'figures': opts.figures,
            'progress': not opts.quiet}


def _default_out(bag: str, suffix: str) -> Path:
    p = Path(bag.rstrip('/'))
    return p.with_name(p.name.removesuffix('.mcap') + suffix)


def _run(prog: str, work: Callable[[], object], out: Path) -> int:
    """Run ``work`` (an analysis into ``out``); print its table and ``out``, or one error line."""
    result, status = attempt(prog, work, BagError, 1, writing=str(out))
    if status:
        return status
    print(result.markdown())
    print(f'written to {out}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``analyze BAG [--out DIR]``: print the metrics table and the output folder."""
    p = CommandParser(prog='analyze', description='Metrics and figures of one recorded mrfob run.')
    p.add_argument('bag', metavar='BAG', help='bag directory (or .mcap file)')
    _common(p)
    opts = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    out = Path(opts.out) if opts.out else _default_out(opts.bag, '_analysis')
    return _run('analyze', lambda: analyze_bag(opts.bag, out, **_kwargs(opts)), out)


def compare_main(argv: Sequence[str] | None = None) -> int:
    """``compare BAG... [--out DIR]``: print the comparison table and the output folder."""
    p = CommandParser(prog='compare', description='Several recorded mrfob runs side by side.')
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag directories (or .mcap files)')
    p.add_argument('--labels', nargs='+', default=None, help='run names (default: bag names)')
    _common(p)
    opts = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    out = Path(opts.out) if opts.out else _default_out(opts.bags[0], '_compare')
    if opts.labels and len(opts.labels) > len(opts.bags):
        p.error(f'{len(opts.labels)} labels for {len(opts.bags)} bags')
    return _run('compare', lambda: compare_bags(opts.bags, out, labels=opts.labels,
                                                **_kwargs(opts)), out)
