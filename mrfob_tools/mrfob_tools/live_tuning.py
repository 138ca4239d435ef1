"""Live-tuning demo: change J_r, f_r and omega_q with ``ros2 param set`` during a recorded run.

``ros2 run mrfob_tools live_tuning [--out DIR] [--processes LAYOUT]`` brings up the four
nodes and the recorder in real time as ``bringup --record`` does (wall-clock timers, the
validation presets of ``mrfob_sim/config`` and ``mrfob_control/config``, i.e. the Fig. 7
set-up; ``--processes`` as bringup's: one process by default, ``each`` for one per node),
then, while they run, calls the ``ros2`` command exactly as a user would:

    ros2 param set /controller J_r 0.2        # accepted
    ros2 param set /controller f_r 0.0        # accepted
    ros2 param set /controller omega_q 251.33 # accepted
    ros2 param set /controller J_r 0.1        # refused: J_r < J_m breaks passivity

It waits until everything is up (:meth:`mrfob_tools.bringup.Bringup.wait_ready`: every
node ready, the recorder recording their topics) and, before the first ``ros2 param set``,
for ``ros2 param get`` to answer (the node is discovered). It stops everything (SIGINT: the
bag is closed cleanly), analyses the bag and writes ``DIR/report.md``: the commands with their
output, and the metrics per segment between the change points the analysis found in
``/parameter_events``. It exits 1 when any step does not do what it shows: a node not ready or
not discovered, a set accepted that should be refused or the reverse, a node that died, an
accepted change missing from the bag. Real time on a shared 2-core
machine misses ticks (the controller's own counters in the bag say how many); the numbers
change from run to run, unlike the lockstep experiment.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys
import time

from mrfob_tools.bringup import Bringup, BringupError
from mrfob_tools.cli import CommandParser, report_error

__all__ = ['CHANGES', 'main', 'run_demo']

# (seconds after the nodes are ready, parameter, value as typed, whether the controller
# accepts it)
CHANGES = (
    (4.0, 'J_r', '0.2', True),
    (8.0, 'f_r', '0.0', True),
    (12.0, 'omega_q', '251.33', True),
    (14.0, 'J_r', '0.1', False),  # J_r < J_m breaks passivity (Lemma 1)
)
READY_TIMEOUT = 60.0  # [s] for the nodes' "ready:" lines (a loaded 2-core machine is slow)
DISCOVERY_TIMEOUT = 20.0  # [s] for the controller's parameter service before the first set


def _ros2(*args: str, timeout: float = 30.0) -> tuple[int, str]:
    """Run ``ros2 ARGS`` as a user would; return (exit status, what it printed)."""
    try:
        r = subprocess.run(['ros2', *args], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return 124, f'ros2 {" ".join(args)}: no answer within {timeout:g} s'
    return r.returncode, (r.stdout + r.stderr).strip()


def _wait_discovered(name: str) -> tuple[bool, str]:
    """Wait until ``ros2 param get /controller NAME`` answers (the node is discovered)."""
    deadline = time.monotonic() + DISCOVERY_TIMEOUT
    while True:
        code, said = _ros2('param', 'get', '/controller', name)
        if code == 0 or time.monotonic() > deadline:
            return code == 0, said
        time.sleep(0.5)


def _run_changes(system: Bringup, duration: float, steps: list[dict], failures: list[str],
                 bag: Path, log) -> None:
    """Run the ``ros2 param set`` steps at their times, while ``system`` runs."""
    start = time.monotonic()
    if not failures:
        log(f'all ready; running for {duration:g} s, recording {bag}')
    found = False
    for at, name, value, accept in CHANGES if not failures else ():
        # Discovery once, in the time before the first step is due (a ros2 call takes
        # 0.3-3 s on a loaded 2-core machine). A get before every set made the later sets
        # seconds late (the 12 s and 14 s ones at 15.8 and 21.7 s in a newcomer's run).
        if not found:
            found, said = _wait_discovered(name)
        time.sleep(max(0.0, start + at - time.monotonic()))
        cmd = ['ros2', 'param', 'set', '/controller', name, value]
        issued = time.monotonic() - start
        if found:
            code, said = _ros2(*cmd[1:])
            problem = _set_outcome(code, said, accept)
        else:
            problem = f'/controller not discovered within {DISCOVERY_TIMEOUT:g} s: {said}'
        steps.append({'t': issued, 'took': time.monotonic() - start - issued,
                      'cmd': ' '.join(cmd), 'said': said, 'problem': problem})
        log(f'  t = {issued:5.2f} s  $ {" ".join(cmd)}\n      {said}'
            + (f'\n      FAILED: {problem}' if problem else ''))
        if problem:
            failures.append(f'{" ".join(cmd)}: {problem}')
    time.sleep(max(0.0, start + duration - time.monotonic()) if not failures else 0.0)
    for name, status in system.exited().items():
        failures.append(f'{name} exited with status {status} during the run (see its lines '
                        'in bringup.log)')


def _set_outcome(code: int, said: str, accept: bool) -> str | None:
    """Return what is wrong with one ``ros2 param set`` (None: it did what it shows)."""
    if accept and not (code == 0 and said.startswith('Set parameter successful')):
        return f'expected "Set parameter successful", got: {said or f"exit status {code}"}'
    if not accept and not said.startswith('Setting parameter failed'):
        return f'expected "Setting parameter failed: ...", got: {said or f"exit status {code}"}'
    return None


def _missing_change_points(report, steps) -> list[str]:
    """List accepted sets missing from the bag's /parameter_events and refused ones in it."""
    events = [(name, value) for _t, node, name, value, changed in report.run.params
              if changed and node.lstrip('/') == 'controller']
    wrong = []
    for (_at, name, value, accept), step in zip(CHANGES, steps, strict=True):
        if step['problem']:
            continue
        seen = any(n == name and isinstance(v, (int, float)) and
                   math.isclose(v, float(value), rel_tol=1e-9, abs_tol=1e-12)
                   for n, v in events)
        if seen != accept:
            wrong.append(f'{name} := {value} {"missing from" if accept else "appears in"} the '
                         "bag's /parameter_events")
    return wrong


def run_demo(out: Path, *, duration: float = 18.0, log=print,
             processes: str = 'one') -> tuple[Path, list[str]]:
    """Run the demo into ``out`` (replaced); return (report.md, the failed steps)."""
    from mrfob_tools.analyze import analyze_bag
    from mrfob_tools.bag import BagError

    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    bag = out / 'bag'
    steps: list[dict] = []
    failures: list[str] = []
    with open(out / 'bringup.log', 'w', encoding='utf-8') as output:
        # A 100 Hz reference is plenty for a 0.2 Hz square wave and leaves CPU to the loop.
        system = Bringup('validation', record=bag, processes=processes,
                         node_args={'reference': ['-p', 'rate_hz:=100.0']},
                         output=lambda line: print(line, file=output, flush=True))
        log(f'bringing up the nodes and the recorder (real time, {len(system.groups)} '
            'process(es)), waiting for them')
        try:
            system.start()
            system.wait_ready(READY_TIMEOUT)
        except BringupError as exc:
            failures.append(f'{exc} (see {out / "bringup.log"})')
        try:
            _run_changes(system, duration, steps, failures, bag, log)
        finally:
            system.stop()
    lines = ['# Live tuning with `ros2 param set` during a recorded real-time run', '',
             'The four nodes (validation presets, Fig. 7 set-up) and the recorder as `bringup '
             '--record` starts them; once they were up, the commands below were run while they '
             'ran (the first once `ros2 param get` answered; t counts from when all were up):',
             '', '```']
    for st in steps:
        lines += [f'# t = {st["t"]:.2f} s (answered {st["took"]:.2f} s later)', f'$ {st["cmd"]}',
                  st['said']]
        if st['problem']:
            lines.append(f'# FAILED: {st["problem"]}')
    lines += ['```', '']
    if (bag / 'metadata.yaml').exists() or any(bag.glob('*.mcap')):
        log('analysing the bag')
        # No energy balance here: in real time the actuator's ground truth and the
        # controller's ticks run on separate timers, so their stamps do not pair up tick by
        # tick and E_frc - E_MR-FOB would compare different instants (lockstep runs have it).
        try:
            report = analyze_bag(bag, out / 'analysis', label='live tuning (real time)',
                                 progress=False, energy=False)
        except BagError as exc:
            failures.append(f'the bag cannot be analysed: {exc}')
        else:
            failures += _missing_change_points(report, steps) if steps else []
            lines += ['## Metrics per segment (change points from /parameter_events)', '',
                      report.markdown(level=3), '']
    else:
        failures.append(f'the recorder wrote no bag in {bag} (see {out / "bringup.log"})')
    lines += ['## Result', '']
    lines += [f'- FAILED: {f}' for f in failures] or [
        f'- every step did what it shows: {sum(c[3] for c in CHANGES)} changes accepted, '
        f'{sum(not c[3] for c in CHANGES)} refused, each accepted one a change point in the bag']
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path, failures


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point; see the module docstring."""
    parser = CommandParser(prog='live_tuning', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('reports/live_tuning'),
                        help='report folder, replaced if it exists (default: %(default)s)')
    parser.add_argument('--duration', type=float, default=18.0,
                        help='wall-clock run time [s] (>= 15, the last change is at 14 s)')
    parser.add_argument('--processes', default='one', metavar='LAYOUT',
                        help="where the nodes run, as bringup's --processes")
    args = parser.parse_args(argv)
    if not args.duration >= 15.0:
        return report_error('live_tuning', '--duration must be >= 15 s', 2)
    if shutil.which('ros2') is None:
        return report_error('live_tuning',
                            'no ros2 command on PATH (run through scripts/in_env)', 2)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    path, failures = run_demo(args.out, duration=args.duration, processes=args.processes,
                              log=lambda m: print(m, file=sys.stderr, flush=True))
    print(path.read_text(encoding='utf-8'))
    print(f'report: {path.resolve()}')
    if failures:
        print(f'live_tuning: {len(failures)} step(s) failed: {failures[0]}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
