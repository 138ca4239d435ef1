"""The paper's experimental protocol (Section V, Fig. 7) through the ROS nodes: the main job.

``ros2 run mrfob_tools experiment [--out DIR]`` runs the Fig. 7 scenario (square-wave
reference, soft then stiff environment, validation friction) in lockstep once per controller
(PD, PD + model-based, PD + MR-FOB f_r = 0, PD + MR-FOB f_r = f_m), records a bag per run with
the recorder node, analyses each bag and compares them, and writes a report folder:

    DIR/report.md        metrics table (from the bags) next to the offline runner's figures
    DIR/comparison.png   the four panels of Fig. 7 (from the bags)
    DIR/bags/<run>/      one rosbag2 bag per controller (MCAP)
    DIR/runs/<run>/      per-run analysis (metrics JSON/Markdown, aligned CSV, figures)

It ends by printing the table and the report path. No argument is needed; the default
folder is ``reports/experiment`` (replaced on each run, being this command's own output).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import dataclasses
import math
from pathlib import Path
import re
import shutil
import sys
import time

import numpy as np

from mrfob_tools.cli import CommandParser, report_error

__all__ = ['main', 'run_experiment']

# The run starts once actuator_state has its three subscribers: controller, environment and
# the recorder (so that the bag holds every step from t = 0).
_SUBSCRIBERS = 3


def _slug(label: str) -> str:
    return re.sub(r'[^a-z0-9]+', '_', label.lower()).strip('_')


def _record_run(scenario, spec, bag: Path, duration: float | None, log) -> None:
    """Run one controller through the nodes in lockstep while the recorder writes ``bag``."""
    from rclpy.parameter import Parameter

    from mrfob_tools.bag import BagWriter
    from mrfob_tools.record_node import RecordNode
    from mrfob_tools.stack import run_stack

    writer = BagWriter(bag, storage='mcap')
    writer.open()
    recorders = []

    def extra(context):
        recorders.append(RecordNode(writer, context=context, parameter_overrides=[
            Parameter('use_sim_time', value=True)]))
        return recorders

    try:
        run_stack(scenario, spec, extra_nodes=extra, collect=False, duration=duration,
                  # lockstep_timeout: an exact run must never take a zero-torque step because
                  # the machine was slow (simulation time waits meanwhile, no physics lost).
                  actuator_overrides={'wait_for_subscribers': _SUBSCRIBERS,
                                      'start_delay': 0.5, 'lockstep_timeout': 60.0},
                  progress=lambda t: log(f'    t = {t:5.1f} s'), timeout=600.0, drain=0.3)
    finally:
        for recorder in recorders:
            recorder.close()
    log('    ' + recorders[0].summary().splitlines()[0])


def _offline_rmse(scenario, duration: float | None) -> list[float]:
    """tau_err RMSE of the offline runner with the nodes' split coupling, per controller."""
    from mrfob_tools.offline.runner import simulate
    plant = dataclasses.replace(scenario.plant, coupling='split_extrapolate',
                                **({'duration': duration} if duration else {}))
    return [float(np.sqrt(np.mean(simulate(plant, c.params, scenario.reference).tau_err**2)))
            for c in scenario.controllers]


def run_experiment(out: Path, *, scenario_name: str = 'fig7', duration: float | None = None,
                   log=print) -> Path:
    """Run, record, analyse and compare; return the path of report.md."""
    from mrfob_tools.analyze import compare_bags
    from mrfob_tools.offline.scenario import load_scenario

    scenario = load_scenario(scenario_name)
    if out.exists():
        shutil.rmtree(out)
    (out / 'bags').mkdir(parents=True)
    bags, labels = [], []
    t0 = time.monotonic()
    n = len(scenario.controllers)
    for i, spec in enumerate(scenario.controllers):
        bag = out / 'bags' / f'{i}_{_slug(spec.label)}'
        log(f'[{i + 1}/{n}] {spec.label}: lockstep run, recording {bag}')
        _record_run(scenario, spec, bag, duration, log)
        bags.append(bag)
        labels.append(spec.label)
    log(f'analysing {n} bags')
    comparison = compare_bags(bags, out / 'runs', labels=labels)
    offline = _offline_rmse(scenario, duration)
    wall = time.monotonic() - t0
    sim = scenario.plant.duration if duration is None else duration

    rows = ['| controller | RMSE tau_err, bag [N m] | RMSE tau_err, offline runner [N m] |',
            '|---|---|---|']
    for report, rmse_off in zip(comparison.reports, offline, strict=True):
        rmse_bag = report.overall.get('rmse_tau_err', math.nan)
        rows.append(f'| {report.label} | {rmse_bag:.6g} | {rmse_off:.6g} |')
    figure = comparison.files.get('fig7_compare')
    if figure is not None:
        shutil.copy(figure, out / 'comparison.png')
    text = '\n'.join([
        f'# {scenario.title}: through the ROS nodes (lockstep)', '',
        f'{n} runs of {sim:g} s simulated at {1 / scenario.plant.controller_period:g} Hz in '
        f'{wall:.0f} s wall time. Bags: `bags/`; per-run analysis: `runs/`.', '',
        '## Metrics from the bags (per segment)', '', comparison.markdown(), '',
        '## Bag against the offline runner (same split coupling)', '', *rows, '',
        '![Fig. 7 through the nodes](comparison.png)', ''])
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
    args = parser.parse_args(argv)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        return report_error('experiment', f'--duration {args.duration} must be > 0', 2)
    try:
        report = run_experiment(args.out, scenario_name=args.scenario, duration=args.duration,
                                log=lambda m: print(m, file=sys.stderr, flush=True))
    except ValueError as exc:
        return report_error('experiment', exc, 2)
    print(report.read_text(encoding='utf-8').split('![')[0].rstrip())
    print(f'\nreport: {report.resolve()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
