"""Real time at 2 kHz, measured as a user runs it: bringup with the recorder, and rclpy's floor.

    scripts/in_env python benchmarks/bench_realtime.py [--seconds 20]
        [--presets validation two_joints six_joints arm] [--processes one each]
        [--loads idle hogs] [--repeats 1] [--json PATH] [--keep DIR] [--param N:P:=V ...]

Each set-up is ``ros2 run mrfob_tools bringup --preset P --processes L --record BAG`` for
``--seconds`` of wall time, on the machine as it is ("idle") or beside two CPU hogs
(``mrfob_tools.processes.CpuHogs``), default scheduling. Per run, from /proc over the steady
state (6 s after the start to 2 s before the end: not ``ps``, which averages in the start-up)
and from the bag:

- ticks: controller ticks recorded per 2 kHz over the time the controller ran (the figure of
  ``../shared/tools/rt_measure.py``); states: the plant's (``actuator_state``, or
  ``joint_states``) per 2 kHz the same way;
- scaled: the share of controller ticks run with scaled gains (its /diagnostics, recorded);
- plant/wall: plant time over the recorder's receive time (the environment's stamps), and
  how much of the start the bag misses (the presets switch the environment at 15 s of plant
  time, which dates it);
- truth: ground-truth messages per controller tick;
- cuts: how often the actuator went to 0 N m (a state with ``command_timeout`` or
  ``environment_lost`` after one without, every joint's ``actuator_state``; no node is killed
  here, so every cut is a false one; ``-`` for the joint_state profile, which carries no
  flags). ``--presets validation --loads hogs --seconds 600`` is the ten-minute count;
- cores: CPU of bringup and every process under it [cores]; RSS [MB] summed over them;
- latency: the actuator's in-band loop latency (``ActuatorState.loop_latency``, state to
  command, one joint) p50 [ms], and over the bare rclpy round trip of the same layout, run in
  the same invocation (``floor_nodes.py --pingpong``: in one process for ``one``, two
  processes for ``each``);
- floor: the cores of ``benchmarks/floor_nodes.py`` with the same roles, layout and message
  pattern (bare nodes that only republish) run beside it in the same invocation, and the
  run's cores over it.

Prints one table; never asserts. ``--json`` writes the rows (``benchmarks/report.py`` turns
them into docs/benchmarks.md). A ROS domain of its own (ROS_DOMAIN_ID, default 88),
localhost discovery.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import shutil
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

from mrfob_tools.processes import CpuHogs, process_tree, rss_mb, start_group, stop_groups, \
    tree_cpu_seconds

HZ = 2000.0
HERE = Path(__file__).resolve().parent
JOINTS = {'validation': 1, 'two_joints': 2, 'six_joints': 6, 'arm': 6}
# floor_nodes.py roles per bringup layout: the same nodes in the same processes (the arm: its
# plant is one node, the outer loop stands where the reference does).
FLOOR_ROLES = {'one': ['plant,controller,reference,recorder'],
               'each': ['recorder', 'controller', 'reference', 'environment', 'actuator']}
ARM_FLOOR_ROLES = {'one': FLOOR_ROLES['one'],
                   'each': ['recorder', 'controller', 'reference', 'plant']}


def _stamps(datas) -> np.ndarray:
    """Header stamps [s] of stamped CDR messages (the header comes first in each)."""
    out = np.empty(len(datas))
    for i, d in enumerate(datas):
        sec, nanosec = struct.unpack_from('<iI', d, 4)
        out[i] = sec + nanosec * 1e-9
    return out


def _share(stamps: np.ndarray) -> float:
    """Messages per 2 kHz over their own span [-]."""
    s = np.sort(stamps)
    return s.size / ((s[-1] - s[0]) * HZ) if s.size > 1 and s[-1] > s[0] else math.nan


def bag_figures(bag_path: Path) -> dict:
    """Return the run's figures from its bag (see the module docstring)."""
    from mrfob_tools.bag import decode_messages, open_bag, read_raw

    bag = open_bag(bag_path, recover=True)
    raw = read_raw(bag)
    by = dict(raw)
    out = {}
    ctrl = [t for n, t in by.items() if n.endswith('controller_state')]
    ticks = np.concatenate([_stamps(t.data) for t in ctrl]) if ctrl else np.zeros(0)
    out['ticks'] = _share(ticks) if len(ctrl) == 1 else min(_share(_stamps(t.data))
                                                            for t in ctrl)
    plant = by.get('/actuator_state') or by.get('/joint_states')
    out['states'] = _share(_stamps(plant.data)) if plant else math.nan
    truth = [t for n, t in by.items() if n.endswith('sim_ground_truth')]
    n_ticks = max(len(t.data) for t in ctrl) if ctrl else 0
    out['truth'] = (max(len(t.data) for t in truth) / n_ticks) if truth and n_ticks else \
        math.nan
    rates, starts = [], []
    for name, t in by.items():
        if not name.endswith('environment_state') or not t.data:
            continue
        env = decode_messages(t.data, t.msgtype, bag.typestore)
        stamp = _stamps(t.data)
        order = np.argsort(stamp)
        stamp, recv, k_e = stamp[order], t.log_time[order] * 1e-9, env['k_e'][order]
        rates.append((stamp[-1] - stamp[0]) / (recv[-1] - recv[0]))
        stiff = np.flatnonzero(k_e > 50.0)
        starts.append(stamp[0] - (stamp[stiff[0]] - 15.0) if stiff.size else math.nan)
    out['plant_wall'] = min(rates, key=lambda r: -abs(r - 1)) if rates else math.nan
    out['start_missed'] = max(starts) if starts else math.nan
    cuts, states = [], {}
    for name, t in by.items():  # every joint's actuator_state (not the joint_state profile)
        if name.endswith('actuator_state') and t.data:
            a = states[name] = decode_messages(t.data, t.msgtype, bag.typestore)
            order = np.argsort(_stamps(t.data))
            cut = (a['command_timeout'] | a['environment_lost'])[order].astype(bool)
            cuts.append(int(np.count_nonzero(cut[1:] & ~cut[:-1])))  # not the start's wait
    out['cuts'] = sum(cuts) if cuts else math.nan
    a = states.get('/actuator_state')
    if a is not None:
        lat = a['loop_latency'][np.isfinite(a['loop_latency'])] * 1e3
        out['latency_ms'] = float(np.median(lat)) if lat.size else math.nan
        out['latency_p99_ms'] = float(np.percentile(lat, 99)) if lat.size else math.nan
    else:
        out['latency_ms'] = out['latency_p99_ms'] = math.nan
    scaled = ticked = 0
    diag = by.get('/diagnostics')
    for data in (diag.data if diag else ()):
        for status in bag.deserialize(data, diag.msgtype).status:
            if status.name.startswith('controller'):
                values = {kv.key: kv.value for kv in status.values}
                scaled += int(values.get('gain-scaled ticks', 0))
                ticked += round(float(values.get('ticks per second', 0)))
    out['scaled'] = scaled / ticked if ticked else math.nan
    return out


def _measure(cmd: list[str], seconds: float, log: Path, env: dict) -> dict:
    """Run ``cmd`` (it stops itself after ``seconds``); CPU and RSS of its tree in between."""
    proc = start_group(cmd, log=log, env=env)
    try:
        time.sleep(6.0)
        c0, w0 = tree_cpu_seconds(process_tree(proc.pid)), time.monotonic()
        time.sleep(max(1.0, seconds - 8.0))
        pids = process_tree(proc.pid)
        c1, w1 = tree_cpu_seconds(pids), time.monotonic()
        rss = rss_mb(pids)
        proc.wait(timeout=seconds + 90)
    finally:
        stop_groups([proc], grace=20.0)
    return {'cores': (c1 - c0) / (w1 - w0), 'rss_mb': rss, 'n_processes': len(pids)}


def run_bringup(preset: str, processes: str, seconds: float, workdir: Path, env: dict,
                params: list[str] = ()) -> dict:
    """One bringup run with the recorder (``params``: its ``--param`` items); its figures."""
    bag = workdir / f'{preset}_{processes}'
    shutil.rmtree(bag, ignore_errors=True)
    cmd = ['ros2', 'run', 'mrfob_tools', 'bringup', '--preset', preset, '--processes', processes,
           '--record', str(bag), '--duration', str(seconds),
           *(a for item in params for a in ('--param', item))]
    out = _measure(cmd, seconds, workdir / f'{bag.name}.log', env)
    return {**out, **bag_figures(bag)} if bag.exists() else {**out, 'error': 'no bag'}


def run_floor(preset: str, processes: str, trigger: str, seconds: float, workdir: Path,
              env: dict) -> dict:
    """Run the floor of the same layout: floor_nodes.py processes beside each other."""
    procs = []
    c0 = c1 = 0.0
    try:
        for roles in (ARM_FLOOR_ROLES if preset == 'arm' else FLOOR_ROLES)[processes]:
            procs.append(start_group([sys.executable, str(HERE / 'floor_nodes.py'),
                                      '--joints', str(JOINTS[preset]), '--roles', roles,
                                      '--trigger', trigger, '--seconds', str(seconds)],
                                     log=workdir / f'floor_{roles.replace(",", "_")}.log',
                                     env=env))
        time.sleep(6.0)
        pids = [p for proc in procs for p in process_tree(proc.pid)]
        c0, w0 = tree_cpu_seconds(pids), time.monotonic()
        time.sleep(max(1.0, seconds - 8.0))
        c1, w1 = tree_cpu_seconds(pids), time.monotonic()
    finally:
        stop_groups(procs, grace=10.0)
    return {'floor_cores': (c1 - c0) / (w1 - w0)}


def run_rtt(processes: str, seconds: float, env: dict) -> float:
    """Bare round trip p50 [ms] of the layout (one process, or two)."""
    sides = ['both'] if processes == 'one' else ['pong', 'ping']
    procs = []
    try:
        for side in sides:
            procs.append(subprocess.Popen(
                [sys.executable, str(HERE / 'floor_nodes.py'), '--pingpong', side, '--seconds',
                 str(seconds)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                env=env, start_new_session=True))
        out = procs[-1].communicate(timeout=seconds + 60)[0]
    finally:
        stop_groups(procs, grace=5.0)
    rtt = np.asarray(json.loads(out.strip().splitlines()[-1])['rtt_ns'], dtype=float)
    return float(np.median(rtt)) * 1e-6 if rtt.size else math.nan


def _trigger(preset: str, processes: str) -> str:
    """Return the controller's trigger as bringup runs it: the preset's, else the layout's."""
    import yaml

    from mrfob_control.schemas import controller_schema
    from mrfob_tools.compose import composed_defaults
    from mrfob_tools.presets import installed_config

    data = yaml.safe_load((installed_config('mrfob_control') / f'{preset}.yaml').read_text())
    given = data['controller']['ros__parameters'].get('trigger')
    if given:
        return given
    if processes == 'one':  # composed with its plant
        return composed_defaults(('controller', 'actuator'))['controller']['trigger']
    return controller_schema(['joint1'])['trigger'].default


def _fmt(v, spec: str) -> str:
    return '-' if v is None or (isinstance(v, float) and not math.isfinite(v)) else \
        format(v, spec)


COLUMNS = (('preset', 's'), ('processes', 's'), ('load', 's'), ('ticks', '.1%'),
           ('states', '.1%'), ('scaled', '.1%'), ('plant_wall', '.4f'), ('start_missed', '.2f'),
           ('truth', '.0%'), ('cores', '.2f'), ('floor_cores', '.2f'), ('over_floor', '.2f'),
           ('rss_mb', '.0f'), ('latency_ms', '.3f'), ('rtt_ms', '.3f'), ('over_rtt', '.1f'),
           ('cuts', 'd'))


def main(argv=None) -> int:
    """Run the set-ups; print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seconds', type=float, default=20.0)
    p.add_argument('--presets', nargs='+', default=list(JOINTS), choices=list(JOINTS))
    p.add_argument('--processes', nargs='+', default=['one', 'each'], choices=['one', 'each'])
    p.add_argument('--loads', nargs='+', default=['idle', 'hogs'], choices=['idle', 'hogs'])
    p.add_argument('--repeats', type=int, default=1)
    p.add_argument('--json', type=Path, default=None)
    p.add_argument('--keep', type=Path, default=None, help='keep the bags and logs here')
    p.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                   help="bringup's --param, for every run (e.g. actuator:command_timeout:=0.05)")
    args = p.parse_args(argv)
    env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
    env.setdefault('ROS_DOMAIN_ID', '88')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    workdir = args.keep or Path(tempfile.mkdtemp(prefix='bench_rt.'))
    workdir.mkdir(parents=True, exist_ok=True)
    rows = []
    print(f'# {time.strftime("%Y-%m-%d %H:%M")}, load average {os.getloadavg()[0]:.2f}, '
          f'{args.seconds:g} s per run', flush=True)
    try:
        for _ in range(args.repeats):
            for load in args.loads:
                with CpuHogs(2 if load == 'hogs' else 0, seconds=1e6):
                    rtt = {layout: run_rtt(layout, 8.0, env) for layout in args.processes}
                    for preset in args.presets:
                        for layout in args.processes:
                            row = {'preset': preset, 'processes': layout, 'load': load,
                                   'params': args.param}
                            row.update(run_bringup(preset, layout, args.seconds, workdir, env,
                                                   args.param))
                            row.update(run_floor(preset, layout, _trigger(preset, layout),
                                                 args.seconds, workdir, env))
                            row['over_floor'] = row['cores'] / row['floor_cores']
                            row['rtt_ms'] = rtt[layout]
                            row['over_rtt'] = row['latency_ms'] / rtt[layout]
                            rows.append(row)
                            print(' | '.join(_fmt(row.get(k), f) for k, f in COLUMNS),
                                  flush=True)
    finally:
        if args.keep is None:
            shutil.rmtree(workdir, ignore_errors=True)
    print('\n| ' + ' | '.join(k for k, _ in COLUMNS) + ' |')
    print('|' + '---|' * len(COLUMNS))
    for row in rows:
        print('| ' + ' | '.join(_fmt(row.get(k), f) for k, f in COLUMNS) + ' |')
    if args.json:
        args.json.write_text(json.dumps({'load_average': os.getloadavg(), 'rows': rows},
                                        indent=1, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
