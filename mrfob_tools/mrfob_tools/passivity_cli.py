"""``passivity``: passivity verdicts of the MR-FOB ports (paper Section III) and maps.

Usage::

    ros2 run mrfob_tools passivity --J_m 0.14 --k 58 --J_r 0.154 --f_r 0 --omega_q 628.32
    ros2 run mrfob_tools passivity --preset validation --rate_hz 2000 --port environment
    ros2 run mrfob_tools passivity map --out /tmp/maps --preset simulation --rate_hz 2000

By default prints the verdict the controller's passivity guard gives the setting
(:func:`mrfob_control.core.passivity.guard`, the rule ``ros2 param set`` and ``analyze`` use):
the environment and control ports in continuous time decide; with ``--rate_hz`` the
sampled-data case at that rate is added and can only warn, and the stability of the sampled
loop is judged with the exact stable omega_q range: without delay (a setting unstable there is
refused) and with the one tick of delay of a real-time loop (interface mrfob and joint_state;
these warn). ``--port P`` (repeatable, or
``all``) studies the chosen ports instead: every termination, continuous and sampled-data
(``--delay``: one sample of computation delay), the friction-port rows and the net friction
map theta' -> tau_frc - tau_frc_hat (docs/passivity.md). Each row: verdict, min Re[Z(jw)], the
w where it occurs, the J_r margin. Exit status: 0 passive (the guard accepts, or every chosen
row is passive), 1 not, 2 for bad arguments (one line on stderr). omega_q and omega_d are in
rad/s (the paper quotes Hz: 100 Hz is 2 pi 100 = 628.3 rad/s).
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import sys

from mrfob_control.core.passivity import (
    PORTS,
    EnvironmentImpedance,
    LoopTiming,
    PDClosed,
    Report,
    Sampling,
    SystemParams,
    check_net_friction,
    check_port,
    guard,
    loop_stability,
    port_model,
    stable_omega_q,
    standard_cases,
)
from mrfob_tools.cli import CommandParser, report_error
from mrfob_tools.passivity_maps import write_maps

__all__ = ['main']

PROG = 'passivity'
PRESET_KEYS = ('J_m', 'k', 'J_r', 'f_r', 'omega_q', 'f_m', 'P', 'D', 'omega_d', 'J_e', 'd_e',
               'k_e', 'rate_hz', 'delay')


class UsageError(Exception):
    """Bad values or preset found after parsing: reported as one line, exit status 2."""


def _add_parameters(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group('parameters (SI units; command-line values override the preset)')
    g.add_argument('--preset', help="YAML preset file, or a name: 'simulation', 'validation' "
                   '(Table I columns, installed in share/mrfob_tools/config)')
    g.add_argument('--J_m', type=float, help='actuator inertia J_m [kg m^2]')
    g.add_argument('--k', type=float, help='series stiffness k [N m/rad]')
    g.add_argument('--J_r', type=float, help='MR-FOB reference inertia J_r [kg m^2]')
    g.add_argument('--f_r', type=float, help='MR-FOB reference viscous friction f_r '
                   '[N m s/rad] (default 0)')
    g.add_argument('--omega_q', type=float,
                   help='MR-FOB cut-off omega_q in rad/s, NOT Hz (100 Hz = 628.32 rad/s)')
    g.add_argument('--f_m', type=float, help='viscous friction f_m of the actuator [N m s/rad] '
                   "for Lemma 4's rows (default 0: only the worst case tau_frc = 0)")
    g.add_argument('--P', type=float, help='PD proportional gain [-] (default 5, Table I)')
    g.add_argument('--D', type=float, help='PD derivative gain [s] (default 0.1, Table I)')
    g.add_argument('--omega_d', type=float, help='PD derivative filter cut-off in rad/s '
                   '(default 2 pi 100 = 628.32 rad/s, as the core PD)')
    g.add_argument('--J_e', type=float, help='optional environment inertia J_e [kg m^2]: adds '
                   'control/friction rows with this environment')
    g.add_argument('--d_e', type=float, help='environment damping d_e [N m s/rad] (default 0)')
    g.add_argument('--k_e', type=float, help='environment stiffness k_e [N m/rad] (default 0)')
    g.add_argument('--rate_hz', type=float, help='controller rate 1/T [Hz]: adds the verdicts of '
                   'the sampled-data loop (ZOH, exact discrete MR-FOB)')
    g.add_argument('--delay', action='store_true', default=None,
                   help='sampled-data loop with one sample of computation delay')


def _preset_path(name: str) -> Path:
    path = Path(name)
    if path.suffix in ('.yaml', '.yml') or path.exists():
        return path
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory('mrfob_tools')) / 'config')
    except Exception:  # noqa: BLE001 - not installed or no ROS: fall back to the source tree
        pass
    candidates.append(Path(__file__).resolve().parent.parent / 'config')
    for base in candidates:
        p = base / f'passivity_{name}.yaml'
        if p.exists():
            return p
    msg = f'preset {name!r} not found (looked for passivity_{name}.yaml in '
    msg += ', '.join(str(c) for c in candidates) + ')'
    raise UsageError(msg)


def _load_preset(name: str | None) -> dict:
    if name is None:
        return {}
    import yaml

    path = _preset_path(name)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise UsageError(f'cannot read preset {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise UsageError(f'preset {path} is not valid YAML: {exc}'.splitlines()[0]) from None
    if not isinstance(data, dict):
        raise UsageError(f'preset {path} must be a mapping of parameter: value')
    unknown = sorted(set(data) - set(PRESET_KEYS) - {'name', 'description'})
    if unknown:
        raise UsageError(f'preset {path}: unknown keys {unknown}; allowed {list(PRESET_KEYS)}')
    return data


def _settings(args: argparse.Namespace) -> dict:
    """Merge preset and command line; validate numbers (ValueError -> UsageError)."""
    s = {'f_r': 0.0, 'f_m': 0.0, 'P': 5.0, 'D': 0.1, 'omega_d': 2.0 * math.pi * 100.0,
         'd_e': 0.0, 'k_e': 0.0, 'J_e': None, 'rate_hz': None, 'delay': False}
    s.update(_load_preset(args.preset))
    for key in PRESET_KEYS:
        value = getattr(args, key, None)
        if value is not None:
            s[key] = value
    missing = [k for k in ('J_m', 'k', 'J_r', 'omega_q') if s.get(k) is None]
    if missing:
        raise UsageError('missing ' + ', '.join(f'--{k}' for k in missing)
                         + ' (or give them in --preset)')
    try:
        s['params'] = SystemParams(J_m=s['J_m'], k=s['k'], J_r=s['J_r'], f_r=s['f_r'],
                                   omega_q=s['omega_q'])
        s['pd'] = PDClosed(s['P'], s['D'], s['omega_d'])
        s['env'] = None if s['J_e'] is None else EnvironmentImpedance(s['J_e'], s['d_e'],
                                                                        s['k_e'])
        f_m = s['f_m']
        if isinstance(f_m, bool) or not isinstance(f_m, (int, float)) or not f_m >= 0.0 \
                or not math.isfinite(f_m):
            raise ValueError(f'f_m = {f_m} must be finite and >= 0')
        rate = s['rate_hz']
        s['sampling'] = None if rate is None else Sampling(
            1.0 / rate if isinstance(rate, (int, float)) and rate > 0 and math.isfinite(rate)
            else _bad_rate(rate), bool(s['delay']))
    except (ValueError, TypeError) as exc:
        raise UsageError(str(exc)) from None
    return s


def _bad_rate(rate: object) -> float:
    raise ValueError(f'rate_hz = {rate} must be finite and > 0')


def _header(s: dict) -> str:
    p = s['params']
    lines = [f'MR-FOB passivity: J_m = {p.J_m:g} kg m^2, k = {p.k:g} N m/rad, '
             f'J_r = {p.J_r:g} kg m^2 (J_r/J_m = {p.J_r / p.J_m:.4g}), f_r = {p.f_r:g} N m s/rad, '
             f'omega_q = {p.omega_q:.6g} rad/s ({p.omega_q / (2 * math.pi):.4g} Hz)']
    if s['sampling'] is not None:
        T = s['sampling'].period
        lines.append(f'sampled-data: T = {T:g} s, omega_q T = {p.omega_q * T:.4g}, '
                     f'one-sample delay: {"yes" if s["sampling"].delay else "no"}')
    return '\n'.join(lines)


STUDY_PORTS = (*PORTS, 'net_friction')


def _run_check(argv: list[str]) -> int:
    parser = CommandParser(prog=PROG, description=__doc__.split('\n\n')[0] + ' Subcommand: '
                           f'"{PROG} map --out DIR" writes PNG maps.')
    _add_parameters(parser)
    parser.add_argument('--port', action='append', choices=(*STUDY_PORTS, 'all'),
                        help="study these ports instead of the controller's guard (repeatable;"
                        " 'all': every port, the friction-port rows of eqs. 12, 13, 16 and the "
                        'net friction map included)')
    parser.add_argument('--no-margin', dest='margin', action='store_false',
                        help='skip the J_r margin search (faster)')
    args = parser.parse_args(argv)
    s = _settings(args)
    print(_header(s))
    if not args.port:
        return _guard_verdict(s, args.margin)
    chosen = STUDY_PORTS if 'all' in args.port else tuple(dict.fromkeys(args.port))
    cases = standard_cases(s['f_m'], s['pd'], s['env'])
    samplings = [None] if s['sampling'] is None else [None, s['sampling']]
    verdicts = tuple(check_port(port_model(s['params'], c, sm), margin=args.margin)
                     for sm in samplings for c in cases)
    print(Report(all(v.passive for v in verdicts), '', verdicts).table())
    deciding = [v for v in verdicts if v.port in chosen]
    failed = [v for v in deciding if not v.passive]
    net = None
    if 'net_friction' in chosen:
        p = s['params']
        net = check_net_friction(p.J_m, p.J_r, p.f_r, p.omega_q, s['f_m'])
        print('\n' + net.describe())
    print(f'\nexit status decided by: {", ".join(chosen)} port(s)')
    for v in failed:
        print('  ' + v.summary())
    bad = len(failed) + (net is not None and not net.passive)
    print('result: ' + ('PASSIVE' if not bad else f'NOT PASSIVE ({bad} of '
                                                  f'{len(deciding) + (net is not None)} rows)'))
    return 1 if bad else 0


# The loops the controller judges (ControllerNode._verdict): label, delay, observer torque,
# and whether an unstable one refuses the setting (else it warns).
LOOPS = (('no delay: refused if unstable (lockstep, offline, real time)', 0, 'command', True),
         ('one tick, applied torque: warns (real time, interface mrfob)', 1, 'applied', False),
         ('one tick, own command: warns (real time, interface joint_state)', 1, 'command',
          False))


def _stability_lines(s: dict, period: float) -> tuple[list[str], bool]:
    """Return one line per loop of LOOPS (verdict, exact stable omega_q range), and refused.

    Without friction (f_m = 0), as the controller judges it.
    """
    lines, refused = [], False
    for label, delay, torque, refuses in LOOPS:
        timing = LoopTiming(period, delay, torque)
        verdict = loop_stability(s['params'], s['pd'], timing)
        rng = stable_omega_q(s['params'], s['pd'], timing)
        if rng is None:
            exact = 'no omega_q is stable'
        elif rng[0] == 0.0:
            exact = f'stable for omega_q < {rng[1]:.6g} rad/s' if rng[1] < math.inf else \
                'stable for every omega_q'
        else:
            exact = f'stable for omega_q in ({rng[0]:.6g}, {rng[1]:.6g}) rad/s'
        lines.append(f'  {label}: {verdict.reason} [exact: {exact}]')
        refused |= refuses and not verdict.stable
    return lines, refused


def _guard_verdict(s: dict, margin: bool) -> int:
    """Print the controller's own verdict (:func:`guard`, what ``ros2 param set`` is judged by)."""
    if s['sampling'] is not None and s['sampling'].delay:
        raise UsageError('--delay belongs to the study of the ports (give --port ...): the '
                         "controller's guard judges the loop with and without delay by itself")
    p = s['params']
    period = None if s['sampling'] is None else s['sampling'].period
    verdict = guard(p.J_m, p.k, p.J_r, p.f_r, p.omega_q, sample_period=period, pd=s['pd'],
                    f_m=s['f_m'], margin=margin)
    rows = verdict.continuous.verdicts + (verdict.sampled.verdicts if verdict.sampled else ())
    print(Report(verdict.passive, '', rows).table())
    print("\nthe controller's passivity guard: the environment and control ports in continuous"
          ' time decide (Lemmas 1, 3, 4); the sampled-data case at the controller rate only '
          "warns (the paper's guarantee is continuous-time). The friction-port rows (eqs. 12, "
          '13, 16, which do not follow from the model) and the net friction map: --port all.')
    refused = False
    if period is not None:
        print('\nstability of the sampled loop, spring end free and environment locked, no '
              'friction:')
        lines, refused = _stability_lines(s, period)
        print('\n'.join(lines))
    if verdict.passive and not refused:
        print('result: PASSIVE: the controller accepts this setting'
              + (f'\nwarning: {verdict.warning}' if verdict.warning else ''))
        return 0
    if verdict.passive:
        print(f'result: UNSTABLE: the controller refuses this setting: {verdict.reason}')
        return 1
    print(f'result: NOT PASSIVE: the controller refuses this setting: {verdict.continuous.reason}')
    return 1


def _run_map(argv: list[str]) -> int:
    parser = CommandParser(prog=f'{PROG} map', error_prog=PROG,
                           description='Write PNG maps of the passive region over (J_r/J_m, '
                           'omega_q) for continuous time and, with --rate_hz, the sampled loop, '
                           'and Re[Z(jw)] plots at the chosen point (J_r, omega_q).')
    parser.add_argument('--out', required=True, help='output directory (created)')
    _add_parameters(parser)
    parser.add_argument('--ratio', type=float, nargs=2, default=(0.5, 2.0),
                        metavar=('MIN', 'MAX'), help='J_r/J_m range of the map')
    parser.add_argument('--omega_q_range', type=float, nargs=2,
                        default=(2 * math.pi * 1.0, 2 * math.pi * 1000.0), metavar=('MIN', 'MAX'),
                        help='omega_q range of the map in rad/s (log axis; default 2 pi 1 to '
                        '2 pi 1000 rad/s)')
    parser.add_argument('--resolution', type=int, nargs=2, default=(41, 31), metavar=('NR', 'NW'),
                        help='grid points in J_r/J_m and omega_q')
    args = parser.parse_args(argv)
    s = _settings(args)
    lo, hi = args.ratio
    wlo, whi = args.omega_q_range
    nr, nw = args.resolution
    if not (0 < lo < hi and math.isfinite(hi) and 0 < wlo < whi and math.isfinite(whi)):
        raise UsageError('--ratio and --omega_q_range need 0 < MIN < MAX, finite')
    if nr < 2 or nw < 2 or nr * nw > 40000:
        raise UsageError('--resolution needs 2 <= NR, NW and NR * NW <= 40000')
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f'cannot create {out}: {exc.strerror}') from None
    written = write_maps(out, s['params'], s['sampling'], s['pd'], s['f_m'], s['env'],
                         (lo, hi, nr), (wlo, whi, nw))
    for path in written:
        print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run mrfob_tools passivity``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault('MPLBACKEND', 'Agg')
    try:
        if argv and argv[0] == 'map':
            return _run_map(argv[1:])
        return _run_check(argv)
    except UsageError as exc:
        return report_error(PROG, exc, 2)
    except SystemExit as exc:  # --help (0) and argument errors (2, already reported)
        return exc.code if isinstance(exc.code, int) else 0


if __name__ == '__main__':
    sys.exit(main())
