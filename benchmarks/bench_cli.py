"""Speed of the ``ros2`` stand-in (devtools/ros2_pip): prints figures, never asserts.

Run from the repository root (own ROS domain; the machine's load is not controlled):
    export ROS_DOMAIN_ID=89 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    scripts/in_env python benchmarks/bench_cli.py [--gets 10] [--missing 3] [--probes 40]

A reference node (``ros2 run mrfob_control reference``) is started and waited for, then:

- ``param get``: ``ros2 param get /reference profile`` ``--gets`` times, one after the other;
  wall time of each whole command (process start to exit) [s], median and max.
- ``Node not found``: ``ros2 param get /nonexistent x`` ``--missing`` times (default options).
- discovery: ``--probes`` fresh processes (this script in a hidden role) each create a
  context and a node and time how long until ``/reference`` is in their graph, from just
  before the node's (and its DDS participant's) creation [s]: median, 90th percentile, max.
  This is the bound ``--spin-time`` (``ros2_pip.node.DEFAULT_SPIN_TIME``) has to cover for a
  command to find every node.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import time

PROBE_TIMEOUT = 10.0  # [s] a probe gives up (and reports nan) after this


def _ros2(*args: str) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    result = subprocess.run([shutil.which('ros2'), *args], capture_output=True, text=True,
                            timeout=60)
    return time.perf_counter() - t0, result


def _probe() -> None:
    """Hidden role: print the seconds until /reference is visible to a fresh node."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    t0 = time.perf_counter()  # the DDS participant is created with the node
    node = rclpy.create_node('_bench_cli_probe', context=context,
                             start_parameter_services=False)
    seen = float('nan')
    while time.perf_counter() - t0 < PROBE_TIMEOUT:
        if ('reference', '/') in node.get_node_names_and_namespaces():
            seen = time.perf_counter() - t0
            break
        time.sleep(0.002)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    print(seen)


def _summary(name: str, values: list[float]) -> str:
    ordered = sorted(values)
    p90 = ordered[min(len(ordered) - 1, int(round(0.9 * (len(ordered) - 1))))]
    return (f'{name}: n={len(values)} median {statistics.median(values):.2f} s, '
            f'p90 {p90:.2f} s, max {max(values):.2f} s')


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--gets', type=int, default=10, help='param get calls with the node up')
    p.add_argument('--missing', type=int, default=3, help='param get calls of a missing node')
    p.add_argument('--probes', type=int, default=40, help='fresh discovery probes')
    p.add_argument('--probe', action='store_true', help=argparse.SUPPRESS)
    opts = p.parse_args()
    if opts.probe:
        _probe()
        return
    os.environ.setdefault('ROS_DOMAIN_ID', '89')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    print(f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} '
          f'ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}, '
          f'load average {os.getloadavg()[0]:.2f}')
    ref = subprocess.Popen([shutil.which('ros2'), 'run', 'mrfob_control', 'reference'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           start_new_session=True)
    try:
        deadline = time.monotonic() + 30.0
        while _ros2('param', 'get', '/reference', 'profile', '--timeout', '5')[1].returncode:
            if time.monotonic() > deadline or ref.poll() is not None:
                sys.exit('the reference node did not answer within 30 s')
        time.sleep(1.0)

        gets = []
        for _ in range(opts.gets):
            seconds, result = _ros2('param', 'get', '/reference', 'profile')
            if result.stdout != 'String value is: constant\n':
                sys.exit(f'unexpected answer: {result.stdout!r} {result.stderr!r}')
            gets.append(seconds)
        print(_summary('ros2 param get /reference profile (node up)', gets))
        print('  each [s]: ' + ' '.join(f'{s:.2f}' for s in gets))

        missing = []
        for _ in range(opts.missing):
            seconds, result = _ros2('param', 'get', '/nonexistent', 'x')
            if (result.returncode, result.stderr) != (1, 'Node not found\n'):
                sys.exit(f'unexpected answer: {result.returncode} {result.stderr!r}')
            missing.append(seconds)
        print(_summary('ros2 param get /nonexistent x (Node not found)', missing))

        seen = []
        for _ in range(opts.probes):
            out = subprocess.run([sys.executable, __file__, '--probe'], capture_output=True,
                                 text=True, timeout=60).stdout
            seen.append(float(out.strip() or 'nan'))
        found = [s for s in seen if s == s]
        print(_summary('discovery of /reference by a fresh node', found)
              + f', {len(seen) - len(found)} not found within {PROBE_TIMEOUT:g} s'
              + f', {sum(s <= 0.5 for s in found)} within 0.5 s')
    finally:
        os.killpg(ref.pid, signal.SIGINT)
        ref.wait(timeout=15)


if __name__ == '__main__':
    main()
