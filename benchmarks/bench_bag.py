"""Bag benchmarks: recording at 2 kHz and bulk decoding vs rosbags, printed as figures.

Run: ``scripts/in_env python benchmarks/bench_bag.py [--seconds 5] [--ticks 200000]
[--json PATH]`` (``--json`` also writes the printed figures, for ``benchmarks/report.py``).

recording : this process publishes the six mrfob topics (actuator_state, sim_ground_truth,
    environment_state, tau_m_cmd, controller_state, tau_ref) at ``--rate`` Hz (best effort,
    like the nodes) for ``--seconds``; the recorder runs as ``ros2 run mrfob_tools record`` in
    its own process (once per executor) and is stopped with SIGINT. Printed: messages
    published, received by the recorder, written, dropped (received, not written) and
    the messages in the bag.
decoding : a synthetic bag of ``--ticks`` controller ticks (ControllerState, SimGroundTruth,
    EnvironmentState) is written, its raw messages read once, then decoded (a) by
    :func:`mrfob_tools.bag.decode_messages` and (b) by rosbags' ``deserialize_cdr`` one
    message at a time, in the same run; every field of (a) is checked against (b).
    Targets: ratio >= 10, bulk >= 1e6 messages/s.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import tempfile
import time

import numpy as np

from mrfob_tools.bag import decode_messages, open_bag, read_raw, write_run_bag
from mrfob_tools.bag.decode import _flatten
from mrfob_tools.processes import start_group

TOPICS = ('actuator_state', 'sim_ground_truth', 'environment_state', 'tau_m_cmd',
          'controller_state', 'tau_ref')


def bench_recording(seconds: float, rate: float, executor: str, workdir: Path) -> dict:
    import rclpy
    from mrfob_interfaces import msg as ifc
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data

    bag = workdir / f'rec_{executor}'
    proc = start_group(
        [shutil.which('ros2'), 'run', 'mrfob_tools', 'record', '-o', str(bag),
         '--executor', executor], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, 'PYTHONUNBUFFERED': '1'})
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Node('bench_publisher', context=ctx)
    classes = (ifc.ActuatorState, ifc.SimGroundTruth, ifc.EnvironmentState, ifc.TorqueCommand,
               ifc.ControllerState, ifc.TorqueReference)
    pubs = [node.create_publisher(c, t, qos_profile_sensor_data)
            for c, t in zip(classes, TOPICS, strict=True)]
    end = time.monotonic() + 30.0
    while time.monotonic() < end and not all(p.get_subscription_count() for p in pubs):
        time.sleep(0.05)
    time.sleep(0.5)
    msgs = [c() for c in classes]
    msgs[4].mode = 'mrfob'
    n = 0
    t0 = time.monotonic()
    next_t = t0
    while time.monotonic() - t0 < seconds:
        sec, nsec = divmod(n * int(1e9 / rate), 10**9)
        for p, m in zip(pubs, msgs, strict=True):
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            p.publish(m)
        n += 1
        next_t += 1.0 / rate
        delay = next_t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    achieved = n / (time.monotonic() - t0)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    m = re.search(r'received (\d+), written (\d+), dropped (\d+)', out)
    if not m:
        print(f'recorder output not understood:\n{out}\n{err}')
        return {'executor': executor, 'error': 'recorder output not understood'}
    received, written, dropped = (int(x) for x in m.groups())
    in_bag = open_bag(bag).message_count
    published = n * len(pubs)
    print(f'recording [{executor:6s}]: {seconds:.0f} s at {achieved:.0f} Hz x {len(pubs)} '
          f'topics: published {published}, received {received} '
          f'({100 * received / published:.2f} %), written {written}, dropped {dropped}, '
          f'in bag {in_bag}, not received {published - received}')
    return {'executor': executor, 'seconds': seconds, 'rate_hz': achieved, 'topics': len(pubs),
            'published': published, 'received': received, 'written': written,
            'dropped': dropped, 'in_bag': in_bag}


def bench_decoding(ticks: int, workdir: Path) -> dict:
    t = np.arange(ticks) * 5e-4
    k = np.arange(ticks)
    path = workdir / 'decode'
    write_run_bag(path, t, {'tau_ref': np.sin(t), 'tau_e': np.cos(t), 'tau_err': np.sin(t)
                            - np.cos(t), 'tau_frc_hat': 0.1 * t, 'theta_dot': t, 'tick': k,
                            'mode': 'mrfob', 'j_r': 0.154, 'omega_q': 125.7},
                  ground_truth={'tau_frc': np.sin(t), 'e_frc': t},
                  environment={'q': t, 'k_e': 1000.0})
    bag = open_bag(path)
    t0 = time.perf_counter()
    raw = read_raw(bag)
    t_read = time.perf_counter() - t0
    total = sum(len(r.data) for r in raw.values())
    print(f'reading raw (rosbags AnyReader): {total} messages in {t_read:.3f} s = '
          f'{total / t_read:,.0f} messages/s')
    figures = {'ticks': ticks, 'read_raw': {'messages': total, 'seconds': t_read,
                                            'per_s': total / t_read}, 'topics': []}
    bulk_s = per_s = 0.0
    for topic, r in raw.items():
        t0 = time.perf_counter()
        out = decode_messages(r.data, r.msgtype, bag.typestore)
        t_bulk = time.perf_counter() - t0
        t0 = time.perf_counter()
        objs = [bag.typestore.deserialize_cdr(d, r.msgtype) for d in r.data]
        t_per = time.perf_counter() - t0
        bulk_s += t_bulk
        per_s += t_per
        for name, _ in _flatten(bag.typestore, r.msgtype):  # same values, every field
            parts = name.split('.')
            expected = objs
            for p in parts:
                expected = [getattr(o, p) for o in expected]
            assert out[name].tolist() == expected, (topic, name)
        n = len(r.data)
        print(f'decoding {topic:20s} {n} msgs: bulk {n / t_bulk:12,.0f} msg/s, rosbags '
              f'{n / t_per:10,.0f} msg/s, ratio {t_per / t_bulk:6.1f}x (values equal)')
        figures['topics'].append({'topic': topic, 'messages': n, 'bulk_per_s': n / t_bulk,
                                  'rosbags_per_s': n / t_per, 'ratio': t_per / t_bulk})
    print(f'decoding all: bulk {total / bulk_s:,.0f} msg/s, rosbags {total / per_s:,.0f} '
          f'msg/s, ratio {per_s / bulk_s:.1f}x (targets: >= 10x, >= 1,000,000 msg/s)')
    figures['all'] = {'messages': total, 'bulk_per_s': total / bulk_s,
                      'rosbags_per_s': total / per_s, 'ratio': per_s / bulk_s}
    return figures


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seconds', type=float, default=5.0, help='recording time [s]')
    p.add_argument('--rate', type=float, default=2000.0, help='publication rate [Hz]')
    p.add_argument('--ticks', type=int, default=200_000, help='ticks of the decoding bag')
    p.add_argument('--skip-recording', action='store_true')
    p.add_argument('--json', type=Path, help='also write the figures to this JSON file')
    opts = p.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', '88')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with tempfile.TemporaryDirectory(prefix='bench_bag_') as tmp:
        work = Path(tmp)
        figures = {'decoding': bench_decoding(opts.ticks, work), 'recording': []}
        if not opts.skip_recording:
            for executor in ('events', 'single'):
                figures['recording'].append(
                    bench_recording(opts.seconds, opts.rate, executor, work))
    if opts.json:
        opts.json.write_text(json.dumps(figures, indent=1, default=float))


if __name__ == '__main__':
    main()
