"""Run the benchmarks of docs/benchmarks.md one after the other, then write the page.

    scripts/in_env python benchmarks/run_all.py [--quick] [--only NAME ...] [--dir DIR]
        [--out PATH] [--note TEXT]

``make bench`` runs it (``make bench QUICK=1`` adds ``--quick``). Each benchmark runs as its
own process with its ``--json``; its output is shown and kept in ``DIR/NAME.log``, its figures
in ``DIR/NAME.json``. ``DIR/run.json`` holds the run: commit (and whether the tree is dirty),
UTC times, CPU model, cores, memory, load average before and after, Python and library
versions, and per benchmark the command, its wall time and exit status. Then
``benchmarks/report.py`` turns ``DIR`` into the page; a benchmark that fails is reported there
with the end of its output, and the others still run.

``--quick`` runs every benchmark briefly and none beside CPU hogs (a few minutes, to check the
generator); the page's title then says quick mode, and its default place is
``DIR/benchmarks.md``, not docs/.

ROS: every benchmark runs in ROS_DOMAIN_ID if it is set, else in a free domain claimed for the
whole run (:func:`mrfob_tools.ros_domains.claim_domain_ids`). The discovery range is left to
each benchmark (bench_failsafe.py needs its own).
"""

from __future__ import annotations

import argparse
import contextlib
from datetime import datetime, timezone
import importlib.metadata
import json
import os
from pathlib import Path
import platform
import shlex
import subprocess
import sys
import time

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

# name: (script, full arguments, quick arguments or None to leave it out of a quick run).
# Full: the figures issues 25 and 28 ask for (the real-time matrix of three presets, both
# layouts, idle and two hogs; the controller killed 60 times idle and 30 times beside hogs, in
# both layouts; ten minutes beside two hogs counting false cuts).
# Quick real time runs 18 s: the presets switch the environment at 15 s of plant time, which
# dates the start the bag misses.
SUITE = {
    'core': ('bench_core.py', [], ['--batch', '20', '--ivp-seconds', '0.5']),
    'bag': ('bench_bag.py', [], ['--seconds', '1', '--ticks', '20000']),
    'nodes': ('bench_nodes.py', [], ['--quick']),
    'realtime': ('bench_realtime.py', [],
                 ['--seconds', '18', '--presets', 'validation', '--loads', 'idle']),
    'failsafe_idle': ('bench_failsafe.py', ['--node', 'controller', '--only', 'idle',
                                            '--kills', '60'],
                      ['--node', 'controller', '--only', 'idle', '--kills', '3']),
    'failsafe_hogs': ('bench_failsafe.py', ['--node', 'controller', '--only', 'hogs',
                                            '--kills', '30'], None),
    # Issue 28's ten minutes of bringup (composed, its default) beside two CPU hogs: cuts.
    'soak': ('bench_realtime.py', ['--presets', 'validation', '--processes', 'one', '--loads',
                                   'hogs', '--seconds', '600'], None),
    'cli': ('bench_cli.py', [], ['--calls', '2', '--hogs', '0', '--phases', '2',
                                 '--new-nodes', '2']),
    'arm': ('bench_arm.py', [], ['--ticks', '200', '--repeat', '1']),
}
VERSIONS = ('rclpy', 'numpy', 'numba', 'scipy', 'mujoco', 'rosbags')
ROS_ENV = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION',
           'FASTDDS_BUILTIN_TRANSPORTS')


def _git(*args: str) -> str:
    out = subprocess.run(['git', *args], cwd=ROOT, capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else ''


def _utc() -> str:
    return datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M:%S UTC')


def machine() -> dict:
    """CPU model, cores, memory and system of this machine (from /proc and platform)."""
    info = {'cpu_model': platform.processor() or platform.machine(),
            'cores': os.cpu_count(), 'usable_cores': len(os.sched_getaffinity(0)),
            'system': f'{platform.system()} {platform.release()}'}
    with contextlib.suppress(OSError):
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                info['cpu_model'] = line.split(':', 1)[1].strip()
                break
    with contextlib.suppress(OSError, ValueError, IndexError):
        for line in Path('/proc/meminfo').read_text().splitlines():
            if line.startswith('MemTotal:'):
                info['memory_gib'] = int(line.split()[1]) / 2**20
    return info


def versions() -> dict:
    """Python's and the measured libraries' versions ('-' where one is not installed)."""
    out = {'python': platform.python_version()}
    for name in VERSIONS:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = '-'
    return out


def run_one(name: str, args: list[str], directory: Path, env: dict) -> dict:
    """Run benchmark ``name`` with ``args`` and its ``--json``; its entry of run.json."""
    script = SUITE[name][0]
    json_path = directory / f'{name}.json'
    json_path.unlink(missing_ok=True)
    shown = ['scripts/in_env', 'python', f'benchmarks/{script}', *args, '--json',
             str(json_path.relative_to(ROOT) if json_path.is_relative_to(ROOT) else json_path)]
    print(f'== {name}: {shlex.join(shown)}', flush=True)
    entry = {'command': shlex.join(shown), 'started_utc': _utc(),
             'load_before': list(os.getloadavg())}
    t0 = time.monotonic()
    lines = []
    with open(directory / f'{name}.log', 'w') as log:
        proc = subprocess.Popen([sys.executable, str(HERE / script), *args, '--json',
                                 str(json_path)], cwd=ROOT, env=env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        for line in proc.stdout:
            sys.stdout.write(line)
            log.write(line)
            lines.append(line.rstrip('\n'))
        proc.wait()
    entry.update(seconds=time.monotonic() - t0, returncode=proc.returncode,
                 load_after=list(os.getloadavg()), tail=lines[-15:])
    print(f'== {name}: {entry["seconds"]:.0f} s, exit status {proc.returncode}', flush=True)
    return entry


def main(argv=None) -> int:
    """Command line entry point; see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--quick', action='store_true', help='each briefly, no CPU hogs')
    p.add_argument('--only', nargs='+', choices=list(SUITE), help='run only these')
    p.add_argument('--dir', type=Path, default=ROOT / 'reports' / 'bench',
                   help='where the JSON files and logs go')
    p.add_argument('--out', type=Path, help='the page (default docs/benchmarks.md; with '
                   '--quick DIR/benchmarks.md)')
    p.add_argument('--note', default='', help='a line for the header (e.g. who else ran)')
    args = p.parse_args(argv)
    out = args.out or (args.dir / 'benchmarks.md' if args.quick else
                       ROOT / 'docs' / 'benchmarks.md')
    names = [n for n in SUITE if (not args.only or n in args.only)
             and (not args.quick or SUITE[n][2] is not None)]
    args.dir.mkdir(parents=True, exist_ok=True)

    import report
    from mrfob_tools.ros_domains import claim_domain_ids

    status = _git('status', '--porcelain', '--untracked-files=no', '--', '.',
                  ':!docs/benchmarks.md')
    command = 'make bench' + (' QUICK=1' if args.quick else '')
    if args.only:
        command = f'{shlex.join(["python", "benchmarks/run_all.py", *(argv or sys.argv[1:])])}'
    run = {'command': command, 'quick': args.quick, 'note': args.note,
           'commit': _git('rev-parse', '--short', 'HEAD') or 'unknown', 'dirty': bool(status),
           'started_utc': _utc(), 'machine': machine(), 'versions': versions(),
           'load_before': list(os.getloadavg()), 'benchmarks': {}}
    env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
    given = env.get('ROS_DOMAIN_ID', '').strip()
    with contextlib.nullcontext() if given else claim_domain_ids(1) as claim:
        env['ROS_DOMAIN_ID'] = given or str(claim.ids[0])
        run['ros_env'] = {k: env[k] for k in ROS_ENV if k in env}
        for name in names:
            script, full, quick = SUITE[name]
            run['benchmarks'][name] = run_one(name, quick if args.quick else full, args.dir,
                                              env)
    run.update(finished_utc=_utc(), load_after=list(os.getloadavg()))
    (args.dir / 'run.json').write_text(json.dumps(run, indent=1))
    report.write(args.dir, out)
    total = sum(e['seconds'] for e in run['benchmarks'].values())
    failed = [n for n, e in run['benchmarks'].items() if e['returncode']]
    print(f'wrote {out} ({total / 60:.1f} min of benchmarks'
          + (f'; failed: {", ".join(failed)}' if failed else '') + ')')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
