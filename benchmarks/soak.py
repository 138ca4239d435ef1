"""Soak run (not CI): the four nodes in realtime with the recorder, for --minutes; print figures.

    scripts/in_env python benchmarks/soak.py --minutes 10 [--hogs 2]

The actuator, environment, reference and controller run in this process (realtime, Fig. 7
scenario, PD + MR-FOB f_r = f_m, 2 kHz) as `ros2 run mrfob_tools stack --timing realtime`
does; the recorder runs as its own `ros2 run mrfob_tools record` process, as in the README's
demo. A watch node counts what the nodes publish (O(1) memory). Reported at the end:

- memory growth [MB, MB/min] of this process (the four nodes) and of the recorder, from the
  resident set size sampled every second (linear fit after the first minute, the warm-up);
- loop-rate drift: actuator ticks per second in each minute of wall time, first against last
  minute [%], and the range over the minutes;
- dropped messages: the recorder's own counters (received, written, dropped) and the
  controller ticks against controller_state messages in the bag;
- flags: command_timeout, environment_lost (actuator), stale_input (controller), saturated,
  max |tau_m| and NaN count, over the whole run.

``--hogs N`` runs N busy-loop processes beside it for the whole soak (the issue-13 load).

A ROS domain of its own: ROS_DOMAIN_ID (default 86 if unset), localhost discovery only.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
from pathlib import Path
import re
import shutil
import sys
import tempfile
import time

import numpy as np

from mrfob_tools.processes import CpuHogs, start_group, stop_groups


def _rss_mb(pid: int) -> float:
    """Resident set size of ``pid`` [MB] (NaN if gone)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except (FileNotFoundError, ProcessLookupError):
        pass
    return math.nan


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f'/proc/{p}/task/{p}/children') as f:
                kids = [int(x) for x in f.read().split()]
        except (FileNotFoundError, ProcessLookupError):
            kids = []
        out += kids
        todo += kids
    return out


def _tree_rss(pid: int) -> float:
    return sum(_rss_mb(p) for p in [pid, *_descendants(pid)] if not math.isnan(_rss_mb(p)))


def _watch_node(context):
    from mrfob_interfaces.msg import ActuatorState, ControllerState
    from mrfob_control.ros.timing import state_qos
    from rclpy.node import Node

    class Watch(Node):
        def __init__(self):
            super().__init__('soak_watch', context=context)
            qos = state_qos('realtime')
            self.c = dict.fromkeys(('actuator_state', 'controller_state', 'command_timeout',
                                    'environment_lost', 'stale_input', 'saturated', 'nan',
                                    'over_limit'), 0)
            self.max_tau = 0.0
            self.last_tick = -1
            self.tau_max = 50.0
            self.create_subscription(ActuatorState, 'actuator_state', self._on_act, qos)
            self.create_subscription(ControllerState, 'controller_state', self._on_ctl, qos)

        def _tau(self, tau):
            if not math.isfinite(tau):
                self.c['nan'] += 1
                return
            self.max_tau = max(self.max_tau, abs(tau))
            self.c['over_limit'] += abs(tau) > self.tau_max

        def _on_act(self, m):
            self.c['actuator_state'] += 1
            self.c['command_timeout'] += m.command_timeout
            self.c['environment_lost'] += m.environment_lost
            self.c['saturated'] += m.saturated
            self._tau(m.tau_m)

        def _on_ctl(self, m):
            self.c['controller_state'] += 1
            self.c['stale_input'] += m.stale_input
            self.last_tick = max(self.last_tick, m.tick)
            self._tau(m.tau_m)

    return Watch()


def main(argv=None) -> int:
    """Run the soak and print its figures; return 0 (1 if the recorder failed)."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--minutes', type=float, default=10.0, help='wall-clock duration [min]')
    p.add_argument('--out', type=Path, default=None,
                   help='folder for the bag and soak.json (default: a temporary folder)')
    p.add_argument('--keep-bag', action='store_true', help='keep the bag (~1.5 GB per 10 min)')
    p.add_argument('--hogs', type=int, default=0, help='CPU hog processes beside the soak')
    args = p.parse_args(argv)
    if not (math.isfinite(args.minutes) and args.minutes > 0):
        p.error(f'--minutes {args.minutes} must be > 0')
    os.environ.setdefault('ROS_DOMAIN_ID', '86')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    out = args.out or Path(tempfile.mkdtemp(prefix='mrfob_soak_'))
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'bag'
    if bag.exists():
        shutil.rmtree(bag)
    seconds = args.minutes * 60.0
    print(f'soak: {args.minutes:g} min realtime, ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}, '
          f'bag {bag}', file=sys.stderr, flush=True)

    from mrfob_tools.offline.scenario import load_scenario
    from mrfob_tools.stack import run_stack

    rec_log = open(out / 'recorder.log', 'w')  # noqa: SIM115 (closed below)
    recorder = start_group(['ros2', 'run', 'mrfob_tools', 'record', '-o', str(bag)],
                           log=rec_log, env={**os.environ, 'PYTHONUNBUFFERED': '1'})
    deadline = time.monotonic() + 60.0
    while 'recording to' not in (out / 'recorder.log').read_text() and \
            time.monotonic() < deadline and recorder.poll() is None:
        time.sleep(0.1)

    scenario = load_scenario('fig7')
    spec = scenario.controllers[3]
    samples = []  # (wall, ticks, own RSS [MB], recorder RSS [MB], own CPU [s], load avg)
    watches = []
    t0 = time.monotonic()
    period = scenario.plant.controller_period

    def progress(t_sim):
        now = time.monotonic() - t0
        cpu = os.times()
        with open('/proc/loadavg') as f:
            load = float(f.read().split()[0])
        samples.append((now, round(t_sim / period), _rss_mb(os.getpid()),
                        _tree_rss(recorder.pid), cpu.user + cpu.system, load))
        if len(samples) % 60 == 0:
            print(f'  {now / 60:5.1f} min: {samples[-1][1]} ticks, RSS {samples[-1][2]:.0f} MB '
                  f'(nodes), {samples[-1][3]:.0f} MB (recorder)', file=sys.stderr, flush=True)

    def extra(context):
        watches.append(_watch_node(context))
        return watches

    hogs = CpuHogs(args.hogs, seconds=seconds + 120.0) if args.hogs else contextlib.nullcontext()
    with hogs:
        run_stack(scenario, spec, timing='realtime', duration=seconds, collect=False,
                  extra_nodes=extra, progress=progress, drain=0.5)
    wall = time.monotonic() - t0
    rec_rss_end = _tree_rss(recorder.pid)
    stop_groups([recorder], grace=120.0)  # SIGINT: the recorder closes the bag
    rec_log.close()
    log = (out / 'recorder.log').read_text()
    m = re.search(r'received (\d+), written (\d+), dropped (\d+)', log)
    rec = dict(zip(('received', 'written', 'dropped'),
                   (int(x) for x in m.groups()), strict=True)) if m else {}

    from mrfob_tools.bag import open_bag
    counts = {}
    try:
        b = open_bag(bag)
        counts = {name: t.count for name, t in b.topics.items()}
    except Exception as exc:  # noqa: BLE001 (report whatever went wrong, keep the figures)
        counts = {'error': str(exc)}

    w = watches[0]
    s = np.array(samples)
    minute, cpu_share, loadavg = [], [], []
    windows = [(s[:, 0] >= 60 * i) & (s[:, 0] < 60 * (i + 1)) for i in range(int(s[-1, 0] // 60))]
    if not windows:  # shorter than a minute: halves
        half = s[:, 0] < s[-1, 0] / 2
        windows = [half, ~half]
    for sel in windows:
        if sel.sum() >= 2:
            ws = s[sel]
            span = ws[-1, 0] - ws[0, 0]
            minute.append((ws[-1, 1] - ws[0, 1]) / span)
            cpu_share.append((ws[-1, 4] - ws[0, 4]) / span)  # cores used by the nodes
            loadavg.append(float(np.mean(ws[:, 5])))
    warm = s[:, 0] >= min(60.0, s[-1, 0] / 2)

    def growth(col):
        x, y = s[warm, 0] / 60.0, s[warm, col]
        slope = float(np.polyfit(x, y, 1)[0]) if x.size > 2 else math.nan
        return float(y[0]), float(y[-1]), slope

    nodes_mem, rec_mem = growth(2), growth(3)
    ticks = w.last_tick + 1
    cs_bag = counts.get('/controller_state', 0)
    result = {
        'minutes': wall / 60.0, 'rate_hz_nominal': 1.0 / period,
        'ticks_per_s_per_minute': minute,
        'rate_drift_pct': 100.0 * (minute[-1] - minute[0]) / minute[0],
        'rate_trend_pct_per_minute': (100.0 * float(np.polyfit(np.arange(len(minute)), minute,
                                                                 1)[0]) / float(np.mean(minute))
                                      if len(minute) > 2 else math.nan),
        'nodes_cpu_cores_per_minute': cpu_share, 'load_average_per_minute': loadavg,
        'memory_nodes_mb': nodes_mem, 'memory_recorder_mb': rec_mem,
        'recorder_rss_end_mb': rec_rss_end, 'recorder': rec, 'bag_counts': counts,
        'controller_ticks': ticks, 'controller_state_in_bag': cs_bag,
        'watch': w.c, 'max_abs_tau_m': w.max_tau,
    }
    (out / 'soak.json').write_text(json.dumps(result, indent=2) + '\n')
    print(f'\n## Soak: {wall / 60:.1f} min realtime at {1 / period:g} Hz, recorded'
          + (f', beside {args.hogs} CPU hogs' if args.hogs else '') + '\n')
    print('| figure | value |\n|---|---|')
    print(f'| loop rate, actuator ticks/s (first / last minute) | {minute[0]:.0f} / '
          f'{minute[-1]:.0f} (of {1 / period:g}) |')
    print(f'| loop rate, range over the minutes | {min(minute):.0f} .. {max(minute):.0f} |')
    print(f'| loop-rate drift, last vs first minute | {result["rate_drift_pct"]:+.2f} % |')
    print(f'| loop-rate trend, linear fit over the minutes | '
          f'{result["rate_trend_pct_per_minute"]:+.2f} % of the mean per minute |')
    print(f'| ticks/s per minute | {" ".join(f"{r:.0f}" for r in minute)} |')
    print(f'| CPU used by the nodes per minute [cores] | '
          f'{" ".join(f"{c:.2f}" for c in cpu_share)} |')
    print(f'| machine load average per minute (2 cores) | '
          f'{" ".join(f"{x:.1f}" for x in loadavg)} |')
    print(f'| memory, nodes process (after warm-up -> end) | {nodes_mem[0]:.1f} -> '
          f'{nodes_mem[1]:.1f} MB ({nodes_mem[2]:+.3f} MB/min) |')
    print(f'| memory, recorder process (after warm-up -> end) | {rec_mem[0]:.1f} -> '
          f'{rec_mem[1]:.1f} MB ({rec_mem[2]:+.3f} MB/min) |')
    if rec:
        print(f'| recorder: received / written / dropped | {rec["received"]} / '
              f'{rec["written"]} / {rec["dropped"]} |')
    print(f'| controller ticks / controller_state in the bag | {ticks} / {cs_bag} '
          f'({100.0 * (ticks - cs_bag) / max(ticks, 1):.3f} % not recorded) |')
    print(f'| flags: command_timeout / environment_lost / stale_input | '
          f'{w.c["command_timeout"]} / {w.c["environment_lost"]} / {w.c["stale_input"]} '
          f'(of {w.c["actuator_state"]} / {w.c["actuator_state"]} / '
          f'{w.c["controller_state"]} seen) |')
    print(f'| max abs(tau_m) / over the limit / NaN | {w.max_tau:.3f} N m / '
          f'{w.c["over_limit"]} / {w.c["nan"]} |')
    print(f'\nfigures: {out / "soak.json"}')
    if not args.keep_bag:
        shutil.rmtree(bag, ignore_errors=True)
    return 0 if rec else 1


if __name__ == '__main__':
    sys.exit(main())
