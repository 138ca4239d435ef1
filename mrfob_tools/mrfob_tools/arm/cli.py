"""``ros2 run mrfob_tools arm_experiment [--out DIR] [--nodes]``: the arm experiment.

Runs the protocol of :mod:`mrfob_tools.arm.protocol` (force steps and a sine, soft then stiff
surface) for PD, PD + model-based, PD + DOB, PD + MR-FOB f_r = 0 and f_r = f_m; the same for
PD and MR-FOB f_r = f_m with the outer loop's model masses wrong (``--mass-error``); and the
passivity-guard cases of :mod:`mrfob_tools.arm.passivity`. Writes into DIR (default
``reports/arm``, replaced on each run):

    report.md       the tables (docs/arm.md explains them)
    metrics.json    every number of the report
    joints.png      tau_ref and tau_s of every joint under every controller (Fig. 7 style)
    joint_errors.png  tau_ref - tau_s, the same grid
    force.png       F_d and F at the end effector per controller; force_zoom.png: a step and
                    the sine, every controller overlaid
    pose.png        the arm at the contact pose
    guard.png       eps_frc per joint and the force, for the guard cases
    bags/<run>/     with ``--nodes``: each controller's run through the ROS nodes

With ``--nodes`` the five controllers also run through the ROS nodes in lockstep (the arm,
outer loop and controller nodes and the recorder in one process per run,
:mod:`mrfob_tools.arm.nodes`), each in a ROS domain of its own with discovery off; the report
then compares each bag with its offline run. The runs go one per process over ``--jobs``
processes (default: the CPUs this process may use). Exit status: 0 on success, 1 when a run
through the nodes fails, 2 on bad arguments.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
import os
from pathlib import Path
import re
import resource
import shutil
import sys
import time

from mrfob_tools.cli import CommandParser, report_error, to_json

__all__ = ['main']


def _run(args):
    """Worker: one run (module-level so that a process pool can pickle it)."""
    from mrfob_tools.arm.runner import run_arm

    protocol, controller = args
    return run_arm(protocol, controller)


def _slug(label: str) -> str:
    return re.sub(r'[^a-z0-9]+', '_', label.lower()).strip('_')


def _claim_domain(domains) -> None:
    """Worker start: a ROS domain of its own, no discovery (before rclpy is imported)."""
    os.environ['ROS_DOMAIN_ID'] = str(domains.get())
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
    os.environ.pop('ROS_STATIC_PEERS', None)


def _run_nodes(args):
    """Worker: one run through the nodes in lockstep, recorded; return the recorder's line."""
    from mrfob_tools.arm.nodes import run_arm_nodes

    protocol, controller, bag = args
    return run_arm_nodes(protocol, controller, bag, timeout=1800.0)


def _node_rows(protocol, controllers, runs, bags, summaries):
    import numpy as np

    from mrfob_tools.arm.metrics import arm_metrics
    from mrfob_tools.arm.nodes import read_arm_bag
    from mrfob_tools.arm.report import NodeRow

    rows = []
    names = ('tau_ref', 'tau_s', 'tau_m', 'theta', 'theta_dot', 'q', 'q_dot', 'tau_frc',
             'tau_frc_hat', 'E_frc', 'E_MRFOB')
    for c, run, bag, summary in zip(controllers, runs, bags, summaries, strict=True):
        got = read_arm_bag(bag, protocol, c.label)
        n = min(got.t.size, run.t.size)
        equal, differ = [], []
        for name in names:
            a, b = getattr(got, name)[:n], getattr(run, name)[:n]
            if np.array_equal(a, b):
                equal.append(name)
            else:
                differ.append((name, float(np.nanmax(np.abs(a - b)))))
        w = arm_metrics(protocol, got).windows
        rows.append(NodeRow(c.label, int(got.t.size), tuple(equal), tuple(differ),
                            float(np.nanmax(np.abs(got.F[:n] - run.F[:n]))),
                            tuple(x.static_F for x in w), tuple(x.surface for x in w), summary))
    return rows


def _parser() -> CommandParser:
    p = CommandParser(prog='arm_experiment', description='The six-joint SEA arm under the '
                      "project's joint controllers, offline: report and figures.")
    p.add_argument('--out', type=Path, default=Path('reports/arm'),
                   help='report folder, replaced (default: reports/arm)')
    p.add_argument('--mass-error', type=float, default=1.1, metavar='FACTOR',
                   help="outer loop's link masses and inertias times FACTOR in the model-error "
                        'runs (default 1.1; 1: skip them)')
    p.add_argument('--no-guard', action='store_true',
                   help='skip the passivity-guard runs')
    p.add_argument('--nodes', action='store_true',
                   help='also run the five controllers through the ROS nodes in lockstep, '
                        'recorded, and compare the bags with the offline runs')
    p.add_argument('--jobs', type=int, default=None,
                   help='processes (default: the CPUs available)')
    return p


def main(argv=None) -> int:
    """Entry point of ``arm_experiment``."""
    args = _parser().parse_args(argv)
    if not (args.mass_error > 0.0 and args.mass_error < 10.0):
        return report_error('arm_experiment', f'--mass-error {args.mass_error} must be in '
                            '(0, 10)', 2)
    jobs = args.jobs or len(os.sched_getaffinity(0))
    if jobs < 1:
        return report_error('arm_experiment', f'--jobs {jobs} must be >= 1', 2)
    from mrfob_tools.arm import figures
    from mrfob_tools.arm.metrics import arm_metrics
    from mrfob_tools.arm.passivity import guard_cases, guard_protocol, guard_rows
    from mrfob_tools.arm.protocol import ArmProtocol, default_controllers
    from mrfob_tools.arm.report import as_json, markdown, nodes_markdown

    start = time.perf_counter()
    out: Path = args.out
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    protocol = ArmProtocol()
    controllers = default_controllers(protocol.arm)
    work = [(protocol, c) for c in controllers]
    wrong = replace(protocol, mass_scale=(args.mass_error,) * protocol.arm.n)
    if args.mass_error != 1.0:
        work += [(wrong, replace(c, label=f'{c.label}, masses x {args.mass_error:g}'))
                 for c in controllers if c.label in ('PD', 'PD + MR-FOB, f_r = f_m')]
    g_protocol = guard_protocol(protocol)
    cases = [] if args.no_guard else guard_cases(g_protocol)
    work += [(c.protocol(g_protocol), c.controller) for c in cases]
    print(f'arm_experiment: {len(work)} runs on {jobs} process(es)', file=sys.stderr,
          flush=True)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        runs = list(pool.map(_run, work))
    node_rows, nodes_wall = [], 0.0
    if args.nodes:
        import multiprocessing

        from mrfob_tools.ros_domains import claim_domain_ids

        bags = [out / 'bags' / f'{i}_{_slug(c.label)}' for i, c in enumerate(controllers)]
        bags[0].parent.mkdir()
        print(f'arm_experiment: {len(controllers)} runs through the nodes (lockstep, recorded) '
              f'on {jobs} process(es)', file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        with claim_domain_ids(jobs) as domains:
            free = multiprocessing.get_context().Queue()
            for d in domains.ids:
                free.put(d)
            try:
                with ProcessPoolExecutor(max_workers=jobs, initializer=_claim_domain,
                                         initargs=(free,)) as pool:
                    summaries = list(pool.map(_run_nodes, [(protocol, c, b) for c, b in
                                                           zip(controllers, bags,
                                                               strict=True)]))
            except RuntimeError as exc:
                return report_error('arm_experiment', f'a run through the nodes failed: {exc}',
                                    1)
        nodes_wall = time.perf_counter() - t0
        node_rows = _node_rows(protocol, controllers, runs[:len(controllers)], bags, summaries)
    main_runs = runs[:len(controllers)]
    error_runs = runs[len(controllers):len(runs) - len(cases)]
    guard_runs = runs[len(runs) - len(cases):]
    metrics = [arm_metrics(protocol, r) for r in main_runs]
    model_error = [arm_metrics(wrong, r) for r in error_runs]
    rows, _ = guard_rows(g_protocol, cases, guard_runs) if cases else ([], [])
    names = ['joints.png', 'joint_errors.png', 'force.png', 'force_zoom.png', 'pose.png']
    figures.plot_joint_torques(protocol, main_runs, out / 'joints.png')
    figures.plot_joint_torques(protocol, main_runs, out / 'joint_errors.png', error=True)
    figures.plot_force(protocol, main_runs, out / 'force.png', out / 'force_zoom.png')
    figures.plot_pose(protocol.arm, max(protocol.step_levels), out / 'pose.png')
    if cases:
        shown = [r for c, r in zip(cases, guard_runs, strict=True)
                 if c.joint in (None, 1) and not c.frictionless]
        figures.plot_passivity(g_protocol, shown, out / 'guard.png')
        names.append('guard.png')
    elapsed = time.perf_counter() - start
    cpu = sum(getattr(resource.getrusage(who), f) for who in (resource.RUSAGE_SELF,
              resource.RUSAGE_CHILDREN) for f in ('ru_utime', 'ru_stime'))
    command = 'ros2 run mrfob_tools arm_experiment ' + ' '.join(
        sys.argv[1:] if argv is None else argv)
    text = markdown(protocol, metrics, model_error, args.mass_error, rows, names, elapsed, cpu,
                    command.strip())
    if node_rows:
        text += '\n' + nodes_markdown(node_rows, nodes_wall)
    (out / 'report.md').write_text(text)
    (out / 'metrics.json').write_text(to_json(as_json(metrics, model_error, rows, node_rows))
                                      + '\n')
    print((out / 'report.md').read_text())
    print(f'arm_experiment: report in {out / "report.md"} ({elapsed:.0f} s, {cpu:.0f} s of CPU '
          'time)', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
