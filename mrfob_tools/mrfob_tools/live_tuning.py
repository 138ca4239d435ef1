"""Live-tuning demo: change J_r, f_r and omega_q with ``ros2 param set`` during a recorded run.

``ros2 run mrfob_tools live_tuning [--out DIR]`` starts the four nodes as separate
``ros2 run`` processes in real time (wall-clock timers, the validation presets of
``mrfob_sim/config`` and ``mrfob_control/config``, i.e. the Fig. 7 set-up) and the recorder,
then, while they run, calls the ``ros2`` command exactly as a user would:

    ros2 param set /controller J_r 0.2        # accepted
    ros2 param set /controller f_r 0.0        # accepted
    ros2 param set /controller omega_q 251.33 # accepted
    ros2 param set /controller J_r 0.1        # refused: J_r < J_m breaks passivity

stops everything (SIGINT: the bag is closed cleanly), analyses the bag and writes
``DIR/report.md``: the commands with their output, and the metrics per segment between the
change points the analysis found in ``/parameter_events``. Real time on a shared 2-core
machine misses ticks (the controller's own counters in the bag say how many); the numbers
change from run to run, unlike the lockstep experiment.
"""

from __future__ import annotations

from collections.abc import Sequence
import os
from pathlib import Path
import shutil
import subprocess
import sys
import time

from mrfob_tools.cli import CommandParser, report_error
from mrfob_tools.processes import start_group, stop_groups

__all__ = ['CHANGES', 'main', 'run_demo']

# (seconds after the start, parameter, value as typed on the command line)
CHANGES = (
    (4.0, 'J_r', '0.2'),
    (8.0, 'f_r', '0.0'),
    (12.0, 'omega_q', '251.33'),
    (14.0, 'J_r', '0.1'),
)


def _share(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package)) / 'config'


def run_demo(out: Path, *, duration: float = 18.0, log=print) -> Path:
    """Run the demo into ``out`` (replaced); return the path of report.md."""
    from mrfob_tools.analyze import analyze_bag

    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    sim, ctl = _share('mrfob_sim') / 'validation.yaml', _share('mrfob_control') / 'validation.yaml'
    nodes = [
        ['mrfob_control', 'controller', '--params-file', str(ctl)],
        # A 100 Hz reference is plenty for a 0.2 Hz square wave and leaves CPU to the loop.
        ['mrfob_control', 'reference', '--params-file', str(ctl), '-p', 'rate_hz:=100.0'],
        ['mrfob_sim', 'environment', '--params-file', str(sim)],
        ['mrfob_sim', 'actuator', '--params-file', str(sim)],
    ]
    bag = out / 'bag'
    processes: list[subprocess.Popen] = []
    transcript = []
    logs = open(out / 'nodes.log', 'w', encoding='utf-8')  # noqa: SIM115 (closed below)
    try:
        processes.append(start_group(['ros2', 'run', 'mrfob_tools', 'record', '-o', str(bag)],
                                     log=logs))
        time.sleep(1.0)
        for pkg, exe, *args in nodes:
            processes.append(start_group(['ros2', 'run', pkg, exe, '--ros-args', *args],
                                         log=logs))
        start = time.monotonic()
        log(f'running {len(nodes)} nodes in real time for {duration:g} s, recording {bag}')
        for at, name, value in CHANGES:
            time.sleep(max(0.0, start + at - time.monotonic()))
            cmd = ['ros2', 'param', 'set', '/controller', name, value]
            result = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
            said = (result.stdout + result.stderr).strip()
            transcript.append((time.monotonic() - start, ' '.join(cmd), said))
            log(f'  t = {transcript[-1][0]:5.2f} s  $ {" ".join(cmd)}\n      {said}')
        time.sleep(max(0.0, start + duration - time.monotonic()))
    finally:
        stop_groups(processes[1:], grace=15.0)  # the nodes first, then the recorder
        stop_groups(processes[:1], grace=15.0)  # closes the bag
        logs.close()
    log('analysing the bag')
    # No energy balance here: in real time the actuator's ground truth and the controller's
    # ticks run on separate timers, so their stamps do not pair up tick by tick and
    # E_frc - E_MR-FOB would compare different instants (lockstep runs have it exactly).
    report = analyze_bag(bag, out / 'analysis', label='live tuning (real time)',
                         progress=False, energy=False)
    lines = ['# Live tuning with `ros2 param set` during a recorded real-time run', '',
             'Four `ros2 run` processes (validation presets, Fig. 7 set-up) and the recorder; '
             'the commands below were run while they ran:', '', '```']
    for t, cmd, said in transcript:
        lines += [f'# t = {t:.2f} s', f'$ {cmd}', said]
    lines += ['```', '', '## Metrics per segment (change points from /parameter_events)', '',
              report.markdown(), '']
    path = out / 'report.md'
    path.write_text('\n'.join(lines), encoding='utf-8')
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point; see the module docstring."""
    parser = CommandParser(prog='live_tuning', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('reports/live_tuning'),
                        help='report folder, replaced if it exists (default: %(default)s)')
    parser.add_argument('--duration', type=float, default=18.0,
                        help='wall-clock run time [s] (>= 15, the last change is at 14 s)')
    args = parser.parse_args(argv)
    if not args.duration >= 15.0:
        return report_error('live_tuning', '--duration must be >= 15 s', 2)
    if shutil.which('ros2') is None:
        return report_error('live_tuning',
                            'no ros2 command on PATH (run through scripts/in_env)', 2)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    path = run_demo(args.out, duration=args.duration,
                    log=lambda m: print(m, file=sys.stderr, flush=True))
    print(path.read_text(encoding='utf-8'))
    print(f'report: {path.resolve()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
