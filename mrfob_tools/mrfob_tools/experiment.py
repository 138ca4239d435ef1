"""The paper's experimental protocol (Section V, Fig. 7) through the ROS nodes: the main job.

``ros2 run mrfob_tools experiment [--out DIR] [--derivative-on FORM]`` runs the Fig. 7 scenario
(square-wave reference, soft then stiff environment, validation friction) in lockstep once per
controller (PD, PD + model-based, PD + MR-FOB f_r = 0, PD + MR-FOB f_r = f_m), records a bag per
run with the recorder node, analyses each bag and compares them, and writes a report folder:

    DIR/report.md        metrics table (from the bags) next to the offline runner's figures;
                         for Fig. 7 also both PD derivative forms side by side (offline), the
                         paper's claims under each, the linear loop's damping and what would
                         make "non-oscillatory" hold (:mod:`mrfob_tools.fig7_claims`)
    DIR/comparison.png   the four panels of Fig. 7 (from the bags)
    DIR/derivative_forms.png  MR-FOB f_r = f_m, D on the error and on the measurement
    DIR/bags/<run>/      one rosbag2 bag per controller (MCAP)
    DIR/runs/<run>/      per-run analysis (metrics JSON/Markdown, aligned CSV, figures)

It ends by printing the table and the report path. No argument is needed; the default
folder is ``reports/experiment`` (replaced on each run, being this command's own output).
``--derivative-on measurement`` runs every controller's PD with D on -tau_e instead of on
tau_err (the scenario file's ``pd.derivative_on``, ``error`` for Fig. 7).

The runs go one per core (``--jobs``, default: the cores available), one process each
(``python -m mrfob_tools.experiment --_run I``); on a terminal each has a progress bar with
its ETA. Each process is isolated from the others and from anything else on the machine: its
four nodes and recorder share one process and one DDS participant, so they need no discovery
and run with ``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF`` (no other process can join them), in a
domain of its own claimed with :func:`mrfob_tools.ros_domains.claim_domain_ids` (the lock
files the test sessions use). A lockstep run computes the same numbers however slowly it runs,
so running them side by side changes no number.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import dataclasses
import math
import os
from pathlib import Path
import pickle
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from mrfob_tools.cli import CommandParser, report_error
from mrfob_tools.processes import start_group, stop_groups

__all__ = ['main', 'run_experiment']

# mrfob_control.core.pd.DERIVATIVE_ON, written out: importing it loads numba, two seconds
# before --help could answer (tests/tools/test_cli.py checks they are the same).
DERIVATIVE_ON = ('error', 'measurement')
# The run starts once actuator_state has its two subscribers: the controller and the recorder
# (so that the bag holds every step from t = 0); the environment shares the actuator's
# process and is coupled in memory (mrfob_sim.plant_link), it subscribes to nothing.
_SUBSCRIBERS = 2


def _slug(label: str) -> str:
    return re.sub(r'[^a-z0-9]+', '_', label.lower()).strip('_')


def _record_run(scenario, spec, bag: Path, duration: float | None,
                progress: Callable[[float], None] | None = None) -> str:
    """Run one controller through the nodes in lockstep while the recorder writes ``bag``.

    ``progress(t)`` gets the simulation time [s] about once a second; returns the recorder's
    summary line.
    """
    from mrfob_tools.stack import run_recorded

    # lockstep_timeout: an exact run must never take a zero-torque step because the machine
    # was slow (simulation time waits meanwhile, no physics lost).
    return run_recorded(scenario, spec, bag, duration=duration, progress=progress,
                        actuator_overrides={'wait_for_subscribers': _SUBSCRIBERS,
                                            'start_delay': 0.5, 'lockstep_timeout': 60.0},
                        timeout=600.0)


def _run_main(scenario_name: str, index: int, bag: Path, duration: float | None,
              analysis: Path, label: str, report: Path, derivative_on: str | None) -> int:
    """Hidden role ``--_run INDEX``: one recorded run, then its analysis; lines on stdout.

    ``progress T`` about once a second (T: simulation time [s]), ``done SUMMARY`` once the
    bag is closed, ``analysed`` once ``analysis`` is written (:func:`analyze_bag` with the
    scenario as protocol) and the RunReport pickled to ``report``; the nodes' log goes to stderr.
    """
    from mrfob_tools.analyze import analyze_bag
    from mrfob_tools.offline.scenario import load_scenario, with_derivative_on

    scenario = with_derivative_on(load_scenario(scenario_name), derivative_on)
    try:
        summary = _record_run(scenario, scenario.controllers[index], bag, duration,
                              progress=lambda t: print(f'progress {t:.6g}', flush=True))
        print(f'done {summary}', flush=True)
        rep = analyze_bag(bag, analysis, label=label, progress=False, protocol=scenario.name)
    except KeyboardInterrupt:  # stopped by the parent (its Ctrl-C): quietly
        return 130
    report.write_bytes(pickle.dumps(rep))
    print('analysed', flush=True)
    return 0


class _Bars:
    """One tqdm progress bar per run (simulated seconds, with ETA) on a terminal, else lines."""

    def __init__(self, labels: Sequence[str], total: float, enabled: bool, log) -> None:
        self.log = log
        self.bars = []
        self.started: set[int] = set()
        if enabled:
            from tqdm import tqdm

            self._tqdm = tqdm
            width = max(len(label) for label in labels)
            self.bars = [tqdm(total=total, desc=label.ljust(width), position=i, leave=True,
                              file=sys.stderr, dynamic_ncols=True, mininterval=0.5,
                              bar_format='{desc} {percentage:3.0f}%|{bar}| {n:.1f}/{total:g} s '
                                         'simulated [{elapsed}<{remaining}]{postfix}')
                         for i, label in enumerate(labels)]

    def update(self, i: int, t: float) -> None:
        if self.bars:
            bar = self.bars[i]
            if i not in self.started:
                # Elapsed time and ETA count from the run's start, not from its process's
                # (imports and node construction take seconds).
                self.started.add(i)
                bar.reset(total=bar.total)
            bar.update(min(t, bar.total) - bar.n)

    def finish(self, i: int, what: str) -> None:
        if self.bars:
            self.update(i, self.bars[i].total)
            self.bars[i].set_postfix_str(what)

    def write(self, message: str) -> None:
        if self.bars:
            self._tqdm.write(message, file=sys.stderr)
        else:
            self.log(message)

    def close(self) -> None:
        for bar in self.bars:
            bar.close()
        self.bars = []


def _pipe_lines(i: int, stream, events: queue.Queue) -> None:
    for line in stream:
        events.put((i, line.rstrip('\n')))
    events.put((i, None))


def _tail(path: Path, n: int = 15) -> str:
    try:
        lines = path.read_text(encoding='utf-8', errors='replace').splitlines()
    except OSError:
        return '  (no log)'
    return '\n'.join(f'  {line}' for line in lines[-n:]) or '  (empty log)'


def default_jobs() -> int:
    """Return the runs to go at a time: the cores this process may use."""
    return max(1, len(os.sched_getaffinity(0)))


def _record_runs(scenario_name: str, labels: Sequence[str], bags: Sequence[Path],
                 duration: float | None, total: float, log, bars: bool,
                 analyses: Sequence[Path], jobs: int, derivative_on: str | None = None) -> list:
    """Record every run, ``jobs`` at a time, each in its own process and ROS domain.

    Each process then analyses its bag into ``analyses[i]`` (labelled ``labels[i]``), while
    the others may still run; returns the Reports in run order.

    The first run that fails stops the others and raises RuntimeError naming it, with its exit
    status and the end of its log. One run per core, not all at once: a lockstep run is a
    chain of hand-offs between threads, and with more runs than cores every hand-off may wait
    for a time slice: on 2 cores, four at once take several times the CPU per run that two
    at once do (``ros2 run mrfob_tools experiment --jobs 4`` against ``--jobs 2`` shows it).
    """
    from mrfob_tools.ros_domains import claim_domain_ids

    n = len(bags)
    jobs = max(1, min(jobs, n))
    processes: list[subprocess.Popen | None] = [None] * n
    events: queue.Queue = queue.Queue()
    progress = None
    with claim_domain_ids(jobs) as domains, \
            tempfile.TemporaryDirectory(prefix='mrfob_experiment_') as tmp:
        logs = [Path(tmp) / f'run_{i}.log' for i in range(n)]
        reports = [Path(tmp) / f'run_{i}.report' for i in range(n)]
        free = list(domains.ids)  # a domain per running process, reused when it ends
        domain_of: dict[int, int] = {}
        log(f'{n} lockstep runs, {jobs} at a time, one process each (ROS domains '
            f'{", ".join(map(str, domains.ids))}, discovery off)')
        for i, (label, bag) in enumerate(zip(labels, bags, strict=True)):
            log(f'[{i + 1}/{n}] {label}: recording {bag}')

        def start(i: int) -> None:
            domain_of[i] = free.pop(0)
            env = {**os.environ, 'ROS_DOMAIN_ID': str(domain_of[i]),
                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF', 'PYTHONUNBUFFERED': '1'}
            env.pop('ROS_STATIC_PEERS', None)
            cmd = [sys.executable, '-m', 'mrfob_tools.experiment', '--scenario',
                   scenario_name, '--_run', str(i), '--_bag', str(bags[i]), '--_analysis',
                   str(analyses[i]), '--_label', labels[i], '--_report', str(reports[i])]
            if duration is not None:
                cmd += ['--duration', repr(duration)]
            if derivative_on is not None:
                cmd += ['--derivative-on', derivative_on]
            with open(logs[i], 'w', encoding='utf-8') as err:
                processes[i] = start_group(cmd, env=env, stdout=subprocess.PIPE,
                                           stderr=err, text=True)
            threading.Thread(target=_pipe_lines, args=(i, processes[i].stdout, events),
                             daemon=True).start()

        failed = None
        try:
            progress = _Bars([f'[{i + 1}/{n}] {label}' for i, label in enumerate(labels)],
                             total, bars, log)
            waiting = list(range(n))
            while waiting and free:
                start(waiting.pop(0))
            running = n - len(waiting)
            while running:
                i, line = events.get()
                if line is None:  # its process is ending
                    running -= 1
                    if processes[i].wait() != 0:
                        failed = i
                        break
                    free.append(domain_of.pop(i))
                    if waiting:
                        start(waiting.pop(0))
                        running += 1
                elif line.startswith('progress '):
                    progress.update(i, float(line.split()[1]))
                elif line.startswith('done '):
                    progress.finish(i, 'analysing')
                    progress.write(f'[{i + 1}/{n}] {line[5:]}')
                elif line == 'analysed':
                    progress.finish(i, 'analysed')
        finally:
            if progress is not None:
                progress.close()
            # reaps; stops the others after a failure
            stop_groups([p for p in processes if p is not None], grace=10.0)
        if failed is not None:
            msg = (f'run {failed + 1} ({labels[failed]}) failed with status '
                   f'{processes[failed].returncode}; the end of its log:\n{_tail(logs[failed])}')
            raise RuntimeError(msg)
        return [pickle.loads(path.read_bytes()) for path in reports]


def _offline_rmse(scenario, duration: float | None) -> list[float]:
    """tau_err RMSE of the offline runner with the nodes' split coupling, per controller."""
    from mrfob_tools.offline.runner import simulate
    plant = dataclasses.replace(scenario.plant, coupling='split_extrapolate',
                                **({'duration': duration} if duration else {}))
    return [float(np.sqrt(np.mean(simulate(plant, c.params, scenario.reference).tau_err**2)))
            for c in scenario.controllers]


def _derivative_forms(scenario, out: Path) -> list[str]:
    """Return the report's section on both PD derivative forms; draw derivative_forms.png.

    Offline, on the full protocol with the nodes' split coupling (the bags equal it).
    """
    from mrfob_tools import fig7_claims as fc

    plant = dataclasses.replace(scenario.plant, coupling='split_extrapolate')
    forms = fc.compare_forms(scenario, plant)
    text = fc.markdown(scenario, forms, fc.check_claims(scenario, forms), fc.damping(scenario),
                       fc.remedies(scenario, plant), level=3)
    fc.figure(scenario, out / 'derivative_forms.png', plant)
    return ['## The PD derivative on the error or on the measurement (offline runner, whole '
            'protocol)', '',
            "The offline runner with the nodes' split coupling, which the bags above equal; "
            'see docs/derivative.md.', '', text,
            '![Both forms, MR-FOB f_r = f_m](derivative_forms.png)', '']


def run_experiment(out: Path, *, scenario_name: str = 'fig7', duration: float | None = None,
                   log=print, bars: bool | None = None, jobs: int | None = None,
                   derivative_on: str | None = None) -> Path:
    """Run, record, analyse and compare; return the path of report.md.

    ``bars``: progress bars on stderr (None: when stderr is a terminal); ``log`` gets the
    other progress lines; ``jobs``: runs at a time (None: :func:`default_jobs`);
    ``derivative_on``: every PD's derivative form (None: the scenario file's).
    """
    from mrfob_tools.analyze.report import compare_reports, run_names
    from mrfob_tools.offline.scenario import load_scenario, with_derivative_on

    scenario = with_derivative_on(load_scenario(scenario_name), derivative_on)
    if out.exists():
        shutil.rmtree(out)
    (out / 'bags').mkdir(parents=True)
    t0 = time.monotonic()
    n = len(scenario.controllers)
    labels = [spec.label for spec in scenario.controllers]
    bags = [out / 'bags' / f'{i}_{_slug(label)}' for i, label in enumerate(labels)]
    sim = scenario.plant.duration if duration is None else duration
    jobs_used = max(1, min(default_jobs() if jobs is None else jobs, n))
    names = run_names(bags, labels)  # as compare_bags names runs and their folders
    reports = _record_runs(scenario_name, names, bags, duration, sim, log,
                           sys.stderr.isatty() if bars is None else bars,
                           [out / 'runs' / name for name in names],
                           jobs_used, derivative_on)
    log(f'comparing {n} runs')
    # A paper scenario: its figures keep the paper's names (fig7_compare.png, runs/*/fig7.png).
    comparison = compare_reports(reports, out / 'runs', protocol=scenario.name)
    offline = _offline_rmse(scenario, duration)
    forms = _derivative_forms(scenario, out) if scenario.figure == 'fig7' else []
    wall = time.monotonic() - t0

    rows = ['| controller | RMSE tau_err, bag [N m] | RMSE tau_err, offline runner [N m] |',
            '|---|---|---|']
    for report, rmse_off in zip(comparison.reports, offline, strict=True):
        rmse_bag = report.overall.get('rmse_tau_err', math.nan)
        rows.append(f'| {report.label} | {rmse_bag:.6g} | {rmse_off:.6g} |')
    figure = comparison.files.get('fig7_compare')
    if figure is not None:
        shutil.copy(figure, out / 'comparison.png')
    used = sorted({c.params.pd.derivative_on for c in scenario.controllers})
    text = '\n'.join([
        f'# {scenario.title}: through the ROS nodes (lockstep)', '',
        f'{n} runs of {sim:g} s simulated at {1 / scenario.plant.controller_period:g} Hz in '
        f'{wall:.0f} s wall time, {jobs_used} at a time (one process each), the PD derivative '
        f'on the {" / ".join(used)} (`derivative_on`). Bags: `bags/`; per-run analysis: '
        '`runs/`.', '',
        '## Metrics from the bags (per segment)', '', comparison.markdown(level=3), '',
        '## Bag against the offline runner (same split coupling)', '', *rows, '',
        '![Fig. 7 through the nodes](comparison.png)', '', *forms])
    report_path = out / 'report.md'
    report_path.write_text(text, encoding='utf-8')
    return report_path


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point; see the module docstring."""
    argv = sys.argv[1:] if argv is None else list(argv)
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument('--protocol', default='fig7')
    if pre.parse_known_args(argv)[0].protocol == 'identification':
        from mrfob_tools.identification.protocol import main as identification_main
        return identification_main(argv)
    parser = CommandParser(
        prog='experiment', description="Reproduce the paper's Fig. 7 protocol through the ROS "
        'nodes in lockstep: one recorded bag per controller, analysed and compared.')
    parser.add_argument('--out', type=Path, default=Path('reports/experiment'),
                        help='report folder, replaced if it exists (default: %(default)s)')
    parser.add_argument('--scenario', default='fig7', help='scenario name (default: fig7)')
    parser.add_argument('--duration', type=float, default=None,
                        help='simulated seconds per run (default: the whole protocol, 30 s)')
    parser.add_argument('--protocol', choices=('fig7', 'identification'), default='fig7',
                        help='fig7 (default) or identification: record the identification '
                        'protocol (see mrfob_tools.identification.protocol; its options: '
                        '--protocol identification --help)')
    parser.add_argument('--derivative-on', choices=DERIVATIVE_ON, default=None,
                        help='what every PD derivative acts on: error (tau_ref - tau_e) or '
                        'measurement (-tau_e, no kick at reference steps); default: the '
                        "scenario file's (error for fig7)")
    parser.add_argument('--jobs', type=int, default=None,
                        help='runs at a time, one process each (default: the cores this '
                        f'process may use, here {default_jobs()})')
    parser.add_argument('--_run', type=int, default=None, help=argparse.SUPPRESS)
    for hidden in ('--_bag', '--_analysis', '--_report'):
        parser.add_argument(hidden, type=Path, default=None, help=argparse.SUPPRESS)
    parser.add_argument('--_label', default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args._run is not None:
        return _run_main(args.scenario, args._run, args._bag, args.duration, args._analysis,
                         args._label, args._report, args.derivative_on)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        return report_error('experiment', f'--duration {args.duration} must be > 0', 2)
    if args.jobs is not None and args.jobs < 1:
        return report_error('experiment', f'--jobs {args.jobs} must be >= 1', 2)
    try:
        report = run_experiment(args.out, scenario_name=args.scenario, duration=args.duration,
                                jobs=args.jobs, derivative_on=args.derivative_on,
                                log=lambda m: print(m, file=sys.stderr, flush=True))
    except ValueError as exc:
        return report_error('experiment', exc, 2)
    except RuntimeError as exc:
        return report_error('experiment', exc, 1)
    except KeyboardInterrupt:
        return report_error('experiment', 'interrupted', 130)
    print(report.read_text(encoding='utf-8').split('![')[0].rstrip())
    print(f'\nreport: {report.resolve()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
