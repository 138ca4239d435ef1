"""The README's real-time run by hand, measured: four `ros2 run` processes plus the recorder.

What a user gets from "Using it": actuator, environment, controller and reference as separate
`ros2 run` processes with the validation presets (Fig. 7 set-up), default scheduling, the
recorder beside them, for ``--seconds`` of wall time; once on the machine as it is ("idle")
and once beside two CPU hogs (``sh -c 'while :; do :; done'``). The bag is read back and the
figures printed are the ones a run must meet:

- when the environment's scheduled switch (15 s of its time) came, in wall time after its
  start (the recorder's receive times from the first recorded environment state on, plus the
  plant time before it; plant time keeps wall time: 15 +- 0.15 s);
- controller ticks recorded per second against the nominal 2 kHz over the time the
  controller ran (its first tick to its last), and against what a bare rclpy 2 kHz timer
  reaches in the same run (``--ceiling``, measured the same way, after its start); the share
  of the whole run, start-up included, for comparison with figures before Dec 24;
- stale_input, environment_lost, command_timeout and saturated ticks;
- max |tau_frc_hat| (true friction stays below 0.7 N m), the soft-segment RMSE of
  tau_ref - tau_e after 1 s (lockstep: 0.0734 N m);
- max |tau_e| and max |u| (a loop that went unstable: the reference stays below 1 N m);
- recorder losses: controller_state ticks missing from the bag (the controller numbers its
  ticks), and the recorder's own summary.

``--retune`` also runs ``ros2 param set /controller`` of J_r 0.2, f_r 0.1 and omega_q 200 at
1/4, 2/4 and 3/4 of the run (the runs by hand of docs/realtime.md: a user tuning it live;
each call is a Python process competing for the CPU). ``--repeats N`` runs each set-up N
times in turn, so that two invocations differing in one parameter can be compared over runs
minutes apart.

Prints a table; never asserts. ``python benchmarks/bench_realtime.py [--seconds 20]
[--only idle|hogs] [--ceiling] [--retune] [--repeats N] [-p stale_periods:=4 ...]
[--actuator-param command_timeout:=0.05 ...] [--keep DIR]``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

NOMINAL_HZ = 2000.0


def _start(cmd: list[str], log: Path) -> subprocess.Popen:
    fh = open(log, 'w', encoding='utf-8')  # noqa: SIM115 (closed with the process)
    return subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(procs: list[subprocess.Popen], grace: float = 15.0) -> None:
    from mrfob_tools.processes import stop_groups
    stop_groups(procs, grace=grace)


@contextlib.contextmanager
def _hogs(n: int):
    procs = [subprocess.Popen(['sh', '-c', 'while :; do :; done'], start_new_session=True)
             for _ in range(n)]
    try:
        yield procs
    finally:
        for p in procs:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def _ceiling(seconds: float) -> float:
    """Share of 2 kHz periods a bare rclpy timer in its own process delivers [-]."""
    code = ('import rclpy,time\nfrom rclpy.experimental import EventsExecutor\nrclpy.init()\n'
            'n=rclpy.create_node("ceiling")\nc=[0]\nn.create_timer(0.0005,lambda:c.__setitem__'
            '(0,c[0]+1))\ne=EventsExecutor();e.add_node(n)\nt=time.monotonic()\n'
            f'while time.monotonic()-t<{seconds}:\n e.spin_once(timeout_sec=0.01)\n'
            f'print(c[0]/({seconds}*2000.0))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=seconds + 60)
    return float(out.stdout.strip().splitlines()[-1])


RETUNE = (('J_r', '0.2'), ('f_r', '0.1'), ('omega_q', '200.0'))


def run_once(seconds: float, workdir: Path, label: str, controller_params=(),
             actuator_params=(), retune: bool = False, environment_params=()) -> dict:
    """Run the four nodes and the recorder for ``seconds``; return the figures of the bag."""
    from mrfob_tools.presets import installed_config
    sim, ctl = (str(installed_config(p) / 'validation.yaml')
                for p in ('mrfob_sim', 'mrfob_control'))
    bag = workdir / f'bag_{label}'
    procs = [_start(['ros2', 'run', 'mrfob_tools', 'record', '-o', str(bag)],
                    workdir / f'record_{label}.log')]
    time.sleep(1.0)
    for pkg, exe, preset in (('mrfob_control', 'controller', ctl),
                             ('mrfob_control', 'reference', ctl),
                             ('mrfob_sim', 'environment', sim),
                             ('mrfob_sim', 'actuator', sim)):
        given = {'controller': controller_params, 'actuator': actuator_params,
                 'environment': environment_params}.get(exe, ())
        extra = [a for kv in given for a in ('-p', kv)]
        procs.append(_start(['ros2', 'run', pkg, exe, '--ros-args', '--params-file', preset,
                             *extra], workdir / f'{exe}_{label}.log'))
    sets_failed = 0
    if retune:
        for name, value in RETUNE:
            time.sleep(seconds / (len(RETUNE) + 1))
            try:
                done = subprocess.run(['ros2', 'param', 'set', '/controller', name, value],
                                      capture_output=True, text=True, timeout=60)
                failed = (done.stdout + done.stderr).strip() if done.returncode else ''
            except subprocess.TimeoutExpired:  # keep the run going: the nodes are stopped below
                failed = 'no answer within 60 s'
            if failed:
                sets_failed += 1
                print(f'{label}: ros2 param set {name} {value} failed: {failed}',
                      file=sys.stderr)
        time.sleep(seconds / (len(RETUNE) + 1))
    else:
        time.sleep(seconds)
    _stop(procs[1:])
    _stop(procs[:1])
    summary = (workdir / f'record_{label}.log').read_text().strip().splitlines()
    figures = _figures(bag, seconds, next((ln for ln in summary if ln.startswith('recorded')),
                                          'no recorder summary'))
    if retune:  # a run whose retuning failed is not the run it is labelled as
        figures['ros2 param set failed'] = f'{sets_failed} of {len(RETUNE)}'
    return figures


def _figures(bag: Path, seconds: float, summary: str) -> dict:
    from mrfob_tools.analyze.loading import missing_ticks
    from mrfob_tools.bag import decode_messages, open_bag, read_raw, stamp_ns

    b = open_bag(bag)
    topics = {t.name.rsplit('/', 1)[-1]: t for t in b.topics.values()}
    raw = read_raw(b, [topics[n].name for n in ('controller_state', 'environment_state',
                                                'actuator_state') if n in topics])
    cs = decode_messages(raw[topics['controller_state'].name].data,
                         'mrfob_interfaces/msg/ControllerState', b.typestore)
    env = decode_messages(raw[topics['environment_state'].name].data,
                          'mrfob_interfaces/msg/EnvironmentState', b.typestore)
    act = decode_messages(raw[topics['actuator_state'].name].data,
                          'mrfob_interfaces/msg/ActuatorState', b.typestore)
    by_stamp = np.argsort(stamp_ns(env), kind='stable')
    te = stamp_ns(env)[by_stamp]
    received = raw[topics['environment_state'].name].log_time[by_stamp]
    j_e = env['j_e'][by_stamp]
    switched = np.flatnonzero(j_e > 0.5)
    # Wall time from the first recorded state to the switch (the recorder's clock), plus
    # the plant time before that first state: 15 s exactly when plant time keeps wall time.
    # (Stamps alone are plant time: their difference is 15 s whatever the wall time did.)
    switch_at = ((received[switched[0]] - received[0]) * 1e-9 + (15.0 - (te[switched[0]]
                 - te[0]) * 1e-9)) if switched.size else float('nan')
    tc = stamp_ns(cs)
    order = np.argsort(tc, kind='stable')
    t = (tc[order] - te[0]) * 1e-9  # on the environment's time base: 15 s = the switch
    err = cs['tau_err'][order]
    ok = np.isfinite(err) & ~cs['stale_input'][order]
    soft = ok & (t >= 1.0) & (t < min(15.0, seconds))
    # The controller's tick share over the time it ran, first tick to last, as the bare
    # timer's ceiling is measured: dividing by the whole run also counted the 1.3-3.3 s its
    # process took to start (Python imports, numba's cache, discovery) as missed ticks.
    ran = (tc.max() - tc.min()) * 1e-9 if len(tc) > 1 else np.nan
    return {
        'switch [s]': switch_at,
        'controller ran [s]': ran,
        'ticks/s': (len(tc) - 1) / ran,
        'ticks %': 100.0 * (len(tc) - 1) / (NOMINAL_HZ * ran),
        'ticks % of the run (incl. start-up)': 100.0 * len(tc) / (NOMINAL_HZ * seconds),
        'stale_input': int(np.count_nonzero(cs['stale_input'])),
        'env_lost': int(np.count_nonzero(act['environment_lost'])),
        'cmd_timeout': int(np.count_nonzero(act['command_timeout'])),
        'saturated': int(np.count_nonzero(cs['saturated'])),
        'max |hat| [N m]': float(np.max(np.abs(cs['tau_frc_hat']))) if len(tc) else np.nan,
        'max |tau_e| [N m]': float(np.max(np.abs(act['tau_e']))) if len(act['tau_e']) else np.nan,
        'max |u| [N m]': float(np.max(np.abs(cs['u']))) if len(tc) else np.nan,
        'soft RMSE [N m]': float(np.sqrt(np.mean(err[soft] ** 2))) if soft.any() else np.nan,
        'ticks missing from the bag': missing_ticks(cs['tick'][order]),
        'recorder': re.sub(r'^recorded \S+: ', '', summary),
    }


def main() -> int:
    """Run the set-ups and print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seconds', type=float, default=20.0)
    p.add_argument('--only', choices=('idle', 'hogs'), default=None)
    p.add_argument('--ceiling', action='store_true',
                   help='also measure a bare rclpy 2 kHz timer beside the run')
    p.add_argument('-p', '--controller-param', action='append', default=[], metavar='NAME:=V',
                   help='an extra -p for the controller (repeatable), e.g. stale_periods:=4')
    p.add_argument('--actuator-param', action='append', default=[], metavar='NAME:=V',
                   help='an extra -p for the actuator (repeatable), e.g. command_timeout:=0.05')
    p.add_argument('--environment-param', action='append', default=[], metavar='NAME:=V',
                   help='an extra -p for the environment (repeatable)')
    p.add_argument('--retune', action='store_true',
                   help='ros2 param set J_r, f_r and omega_q of the controller while it runs')
    p.add_argument('--repeats', type=int, default=1, help='runs of each set-up (default: 1)')
    p.add_argument('--keep', type=Path, default=None, metavar='DIR',
                   help="keep every run's bag and node logs in DIR (default: a temporary "
                   'folder, removed)')
    args = p.parse_args()
    # The default range, as a user runs it (under LOCALHOST rmw_fastrtps adds shared memory
    # whatever the nodes' transport default; mrfob_control.ros.transport); own domain.
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    os.environ.setdefault('ROS_DOMAIN_ID', str(50 + os.getpid() % 40))
    rows = {}
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
    with (contextlib.nullcontext(str(args.keep)) if args.keep is not None
          else tempfile.TemporaryDirectory(prefix='bench_realtime_')) as d:
        for load_kind in ('idle', 'hogs'):
            if args.only and args.only != load_kind:
                continue
            for i in range(args.repeats):
                label = load_kind if args.repeats == 1 else f'{load_kind} {i + 1}'
                with _hogs(2 if load_kind == 'hogs' else 0):
                    load = os.getloadavg()[0]
                    rows[label] = run_once(args.seconds, Path(d), label.replace(' ', '_'),
                                           args.controller_param, args.actuator_param,
                                           args.retune, args.environment_param)
                    if args.ceiling:
                        rows[label]['bare timer %'] = 100.0 * _ceiling(min(args.seconds, 5.0))
                    rows[label]['load avg'] = load
    keys = list(next(iter(rows.values())))
    settings = ', '.join([f'controller {kv}' for kv in args.controller_param]
                        + [f'actuator {kv}' for kv in args.actuator_param]
                        + [f'environment {kv}' for kv in args.environment_param]
                        + (['ros2 param set while running'] if args.retune else []))
    print(f'\nreal time by hand, {args.seconds:g} s per run (four ros2 run processes + '
          'recorder, validation presets, default scheduling'
          + (f'; {settings}' if settings else '') + ')')
    print('| figure | ' + ' | '.join(rows) + ' |')
    print('|---|' + '---|' * len(rows))
    for k in keys:
        cells = [f'{v:.4g}' if isinstance(v, float) else str(v) for v in
                 (rows[r].get(k, '') for r in rows)]
        print(f'| {k} | ' + ' | '.join(cells) + ' |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
