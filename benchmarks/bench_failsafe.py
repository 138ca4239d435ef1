"""Kill -> zero torque, measured: SIGKILL the controller or the environment N times in a run.

    scripts/in_env python benchmarks/bench_failsafe.py [--kills 30] [--only idle|hogs]
        [--node controller|environment] [--transport nodes|DEFAULT|UDPv4|SHM] [--timeouts]
        [--actuator-param NAME:=VALUE ...] [--layouts each composed] [--json PATH]

The four nodes run in real time with the validation presets (Fig. 7 set-up, 2 kHz), as one
`ros2 run` process each (layout ``each``) or with actuator, environment and reference composed
in one process and the controller in its own (``composed``: only the controller is killed
there), the actuator with its preset's ``command_timeout`` and
``environment_timeout``. A probe in this process takes every ``actuator_state``. Each round
waits for a clean loop (0.5 s of states without a flag), SIGKILLs the node's process group
at a random phase, and times, in wall time from the kill:

- controller kill: the first state received with ``command_timeout`` (and tau_m = 0);
- environment kill: the first state received with ``environment_lost`` (and tau_m = 0);

then restarts the node and waits for the loop to recover. ``--actuator-param`` sets actuator
parameters over its preset (``watch_writers:=false``: the timeouts alone, without the check of
the writers' processes, ``mrfob_control.ros.writers``).
The delay is what a monitor on the bus sees: the actuator's decision plus one send, so a
send that blocks behind a dead peer shows in it. The same run prints the loop's health
before the kills (actuator states per second, median and 99th percentile ``loop_latency``),
so that a transport is judged on both. ``--transport`` sets ``FASTDDS_BUILTIN_TRANSPORTS``
for every process; ``nodes`` (the default) leaves it to the nodes (what a user gets).

``--timeouts`` instead records ``--seconds`` (60) of undisturbed loop and prints the
distribution of the longest gap between command arrivals and between environment states in
each second, as the actuator itself measures them (its /diagnostics): what
``command_timeout`` and ``environment_timeout`` must exceed so that load does not cut the
torque (docs/reliability.md). Its last column counts the actuator's ``writer deaths``
(/diagnostics): inputs whose every writer process it found gone while none was killed.

Prints tables; never asserts. ``--json`` also writes the kill rows (each kill's delay and the
table's figures; ``benchmarks/report.py`` turns them into docs/benchmarks.md). A ROS domain of
its own (ROS_DOMAIN_ID, default 87), the default discovery range (under LOCALHOST rmw_fastrtps
maps shared memory whatever the transport setting; ``mrfob_control.ros.transport``). The
machinery: ``mrfob_tools.failsafe``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
from pathlib import Path
import sys
import tempfile

import numpy as np

from mrfob_tools.failsafe import LAYOUTS, arrival_gaps, run_kills
from mrfob_tools.processes import CpuHogs

def _figures(load: str, layout: str, node: str, kills: int, r: dict) -> dict:
    """One kill row: the run's result and its delay statistics [ms]."""
    d = np.array(r['delays'])
    stats = {'min': d.min(), 'median': np.median(d), 'p90': np.percentile(d, 90),
             'p99': np.percentile(d, 99), 'worst': d.max()} if d.size else {}
    return {'load': load, 'layout': layout, 'node': node, 'kills': kills,
            'flagged': int(d.size), **{k: float(v) for k, v in stats.items()}, **r}


def _summary(f: dict) -> str:
    head = f'| {f["load"]} | {f["layout"]} | {f["node"]} |'
    if not f['flagged']:
        return f'{head} 0 | {f["misses"]} | - | - | - | - | - | - | - |'
    return (f'{head} {f["flagged"]} | {f["misses"]} | {f["min"]:.1f} | '
            f'{f["median"]:.1f} | {f["p90"]:.1f} | {f["worst"]:.1f} | '
            f'{f["states/s"]:.0f} | {f["latency p50 [ms]"]:.2f} | {f["latency p99 [ms]"]:.2f} |')


def main() -> int:
    """Command line entry point; see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--kills', type=int, default=30)
    p.add_argument('--only', choices=('idle', 'hogs'), default=None)
    p.add_argument('--node', choices=('controller', 'environment'), default=None)
    p.add_argument('--layouts', nargs='+', choices=tuple(LAYOUTS), default=list(LAYOUTS),
                   help='each: a process per node; composed: the plant and reference in one '
                        'process, the controller in its own (only the controller is killed)')
    p.add_argument('--transport', default='nodes',
                   help='FASTDDS_BUILTIN_TRANSPORTS for every process (nodes: their default)')
    p.add_argument('--timeouts', action='store_true',
                   help='print the gap distributions of an undisturbed 60 s run instead')
    p.add_argument('--seconds', type=float, default=60.0, help='--timeouts: run length [s]')
    p.add_argument('--seed', type=int, default=1)
    p.add_argument('--actuator-param', action='append', default=[], metavar='NAME:=VALUE',
                   help='an actuator parameter over its preset (repeatable)')
    p.add_argument('--fifo', action='store_true',
                   help='every node at sched_priority 50 (SCHED_FIFO), on any CPU')
    p.add_argument('--json', type=Path, help='also write the kill rows to this JSON file')
    args = p.parse_args()
    if args.json and args.timeouts:
        p.error('--json writes the kill rows; --timeouts prints the gap tables only')
    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', '87')
    # Not LOCALHOST: under it rmw_fastrtps configures shared memory itself, whatever
    # FASTDDS_BUILTIN_TRANSPORTS says (mrfob_control.ros.transport); the domain isolates the run.
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    env['PYTHONUNBUFFERED'] = '1'
    if args.transport != 'nodes':
        env['FASTDDS_BUILTIN_TRANSPORTS'] = args.transport
    os.environ.update(env)  # the probe's own participant uses the same transport
    loads = [args.only] if args.only else ['idle', 'hogs']
    nodes = [args.node] if args.node else ['controller', 'environment']
    rows, figures = [], []
    tmp = tempfile.mkdtemp(prefix='failsafe_')  # kept: the nodes' logs
    for load in loads:
        hogs = CpuHogs(2, seconds=3600.0) if load == 'hogs' else contextlib.nullcontext()
        with hogs:
            if args.timeouts:
                for g in arrival_gaps(args.seconds, Path(tmp), env, args.fifo):
                    over = ' | '.join(str(n) for n in g['over'].values())
                    rows.append(f'| {load} | {g["topic"]} | {g["windows"]} | '
                                f'{g["p50"]:.2f} | {g["p90"]:.2f} | {g["max"]:.1f} | '
                                f'{over} | {g["writer deaths"]} |')
                continue
            for layout, node in ((la, n) for la in args.layouts for n in nodes
                                 if n in LAYOUTS[la]):
                print(f'{load}: {args.kills} kills of the {node}, layout {layout} (transport '
                      f'{args.transport})', file=sys.stderr, flush=True)
                r = run_kills((node,), args.kills, Path(tmp), env, args.seed, args.fifo,
                              log=lambda line: print(line, file=sys.stderr, flush=True),
                              params={'actuator': args.actuator_param}, layout=layout)[node]
                figures.append(_figures(load, layout, node, args.kills, r))
                rows.append(_summary(figures[-1]))
    if args.timeouts:
        print(f'longest arrival gap at the actuator per 1 s window, over {args.seconds:g} s '
              f'(transport {args.transport}); the last columns count windows whose gap exceeds')
        print('| load | input | windows | p50 [ms] | p90 [ms] | max [ms] | > 10 ms | > 25 ms | '
              '> 50 ms | > 75 ms | > 100 ms | > 150 ms | writer deaths (false cuts) |')
        print('|---|---|---|---|---|---|---|---|---|---|---|---|---|')
    else:
        print(f'transport: {args.transport}; actuator {args.actuator_param or "preset"}; kill '
              '-> first actuator_state received with the flag and tau_m = 0 [ms, wall time]')
        print('| load | layout | killed | flagged | not flagged | min | median | p90 | worst | '
              'states/s | latency p50 [ms] | p99 [ms] |')
        print('|---|---|---|---|---|---|---|---|---|---|---|---|')
    print('\n'.join(rows))
    if args.json:
        args.json.write_text(json.dumps(
            {'transport': args.transport, 'actuator_params': args.actuator_param,
             'fifo': args.fifo, 'seed': args.seed, 'rows': figures}, indent=1, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
