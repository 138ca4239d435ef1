"""Speed of the ``ros2`` stand-in (devtools/ros2_pip), the four nodes up: prints, never asserts.

Run from the repository root (in ROS_DOMAIN_ID if set, else it claims a free ROS domain of its
own; the machine's load is not controlled, the load average is printed):
    scripts/in_env python benchmarks/bench_cli.py [--calls 5] [--hogs 0 2] [--phases 5]
                                                  [--new-nodes 10] [--no-daemon] [--json PATH]

``--json`` also writes the printed figures (``benchmarks/report.py`` turns them into
docs/benchmarks.md).

The four nodes run as in ``ros2 run mrfob_tools bringup`` (real time, preset validation).
Each row is the wall time of whole commands, process start to exit, as typed at a shell
(the wheels' start-up hook re-executes the interpreter once per command):

- per number of CPU hogs (``--hogs``; busy-loop processes, ``mrfob_tools.processes.CpuHogs``):
  ``ros2 node list``, ``ros2 topic list``, ``ros2 param get /controller J_r`` and ``ros2 param
  set /controller J_r <its value>`` (a set that changes nothing), ``--calls`` times each with
  the daemon running: median and max [s]. Target: median <= 1 s idle, <= 2 s beside two hogs
  (issue 29). ``--no-daemon`` adds the same calls with ``--no-daemon``.
- the first call, ``ros2 param get`` with no daemon running, which starts it.
- per number of hogs, the floor of every call: ``python -c pass`` (the interpreter's start-up
  and exit, with the wheels' re-execution), ``python -S -c pass`` (how ``bin/ros2`` starts
  it) and ``ros2 --help`` (the command without the graph).
- phases (``--phases`` fresh processes, each this script in a hidden role): where the time
  of a call without the daemon goes: import of rclpy, ``rclpy.init``, node (and DDS
  participant) creation, until /controller is in the graph, until its parameter services
  are matched, the GetParameters call, and the exit of the process [s], medians.
- new node (``--new-nodes`` fresh processes): from just before a new node is created until
  the daemon lists it [s] — how soon a just-started node can be asked for.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
from pathlib import Path
import shutil
import statistics
import subprocess
import sys
import time

PHASES = ('import rclpy', 'rclpy.init', 'node', '/controller seen', 'services matched',
          'GetParameters', 'exit')


def _shell_env() -> dict[str, str]:
    """Return this environment as a shell has it after ``source scripts/env.sh``.

    Without the wheels' guard variable, so that every command pays the interpreter's
    re-execution by ``ros_wheels_bootstrapper`` as a command typed at a shell does.
    """
    return {k: v for k, v in os.environ.items() if k != '_ROS_WHEELS_BOOTSTRAP_COMPLETE'}


def _ros2(*args: str) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    result = subprocess.run([shutil.which('ros2'), *args], capture_output=True, text=True,
                            timeout=120, env=_shell_env())
    return time.perf_counter() - t0, result


def _stats(seconds: list[float]) -> dict:
    return {'median': statistics.median(seconds), 'max': max(seconds), 'seconds': seconds}


def _row(name: str, seconds: list[float]) -> str:
    return (f'  {name:<44} median {statistics.median(seconds):5.2f} s  max {max(seconds):5.2f}'
            f' s  ({" ".join(f"{s:.2f}" for s in seconds)})')


# --------------------------------------------------------------------------- hidden roles


def _phases_role() -> None:
    """Print the seconds of each phase of a GetParameters call made without the daemon."""
    t0 = time.perf_counter()
    import rclpy
    from rcl_interfaces.srv import GetParameters
    from rclpy.executors import SingleThreadedExecutor
    t1 = time.perf_counter()
    context = rclpy.Context()
    rclpy.init(context=context)
    t2 = time.perf_counter()
    node = rclpy.create_node('_bench_cli_phases', context=context,
                             start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    t3 = time.perf_counter()
    while ('controller', '/') not in node.get_node_names_and_namespaces():
        executor.spin_once(timeout_sec=0.005)
    t4 = time.perf_counter()
    client = node.create_client(GetParameters, '/controller/get_parameters')
    while not client.service_is_ready():
        executor.spin_once(timeout_sec=0.005)
    t5 = time.perf_counter()
    future = client.call_async(GetParameters.Request(names=['J_r']))
    executor.spin_until_future_complete(future, timeout_sec=10.0)
    t6 = time.perf_counter()
    print(' '.join(f'{b - a:.4f}' for a, b in ((t0, t1), (t1, t2), (t2, t3), (t3, t4),
                                               (t4, t5), (t5, t6))), flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _new_node_role(name: str) -> None:
    """Print time.time() just before node ``name`` is created, then keep it 8 s."""
    import rclpy

    rclpy.init()
    print(time.time(), flush=True)
    node = rclpy.create_node(name)
    time.sleep(8.0)
    node.destroy_node()
    rclpy.try_shutdown()


# --------------------------------------------------------------------------- rows


def _calls(calls: int, set_value: str, extra: tuple[str, ...] = ()) -> dict[str, tuple]:
    """{command: (seconds of each call, how many answered wrongly)}."""
    commands = {
        'ros2 node list': (('node', 'list'), '/controller\n'),
        'ros2 topic list': (('topic', 'list'), '/controller_state\n'),
        'ros2 param get /controller J_r': (('param', 'get', '/controller', 'J_r'),
                                           f'Double value is: {set_value}\n'),
        f'ros2 param set /controller J_r {set_value}': (
            ('param', 'set', '/controller', 'J_r', set_value), 'Set parameter successful\n'),
    }
    rows = {}
    for name, (args, expected) in commands.items():
        seconds, wrong = [], 0
        for _ in range(calls):
            took, result = _ros2(*args, *extra)
            seconds.append(took)
            wrong += result.returncode != 0 or expected not in result.stdout
        rows[name] = (seconds, wrong)
    return rows


def _print_calls(rows: dict[str, tuple]) -> list[dict]:
    out = []
    for name, (seconds, wrong) in rows.items():
        print(_row(name, seconds) + (f'  {wrong} answered wrongly' if wrong else ''))
        out.append({'command': name, **_stats(seconds), 'wrong': wrong})
    return out


def _floor(calls: int) -> list[dict]:
    """Rows of the interpreter's own start-up and exit, the floor of every command."""
    out = []
    for name, command in (('python -c pass', [sys.executable, '-c', 'pass']),
                          ('python -S -c pass (as bin/ros2 starts)',
                           [sys.executable, '-S', '-c', 'pass'])):
        seconds = []
        for _ in range(calls):
            t0 = time.perf_counter()
            subprocess.run(command, check=True, env=_shell_env())
            seconds.append(time.perf_counter() - t0)
        print(_row(name, seconds))
        out.append({'command': name, **_stats(seconds)})
    seconds = [_ros2('--help')[0] for _ in range(calls)]
    print(_row('ros2 --help (no graph)', seconds))
    return [*out, {'command': 'ros2 --help (no graph)', **_stats(seconds)}]


def _phases(n: int) -> list[dict]:
    rows = []
    for _ in range(n):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, __file__, '--role', 'phases'],
                             capture_output=True, text=True, timeout=60)
        total = time.perf_counter() - t0
        values = [float(v) for v in out.stdout.split()]
        rows.append([*values, total - sum(values)])  # the rest: start-up and exit
    print(f'phases of a GetParameters call without the daemon, {n} fresh processes (medians):')
    names = (*PHASES[:-1], 'start-up and exit')
    out = []
    for i, name in enumerate(names):
        column = [r[i] for r in rows]
        print(f'  {name:<24} {statistics.median(column):6.3f} s  (max {max(column):.3f})')
        out.append({'phase': name, **_stats(column)})
    return out


def _new_nodes(n: int) -> dict:
    from ros2_pip.daemon import connect

    graph = connect(start=True)
    seen = []
    for k in range(n):
        name = f'bench_cli_new_{os.getpid()}_{k}'
        process = subprocess.Popen([sys.executable, __file__, '--role', 'new-node', name],
                                   stdout=subprocess.PIPE, text=True)
        t0 = float(process.stdout.readline())
        found = graph.call('find_node', node=f'/{name}', timeout=10.0)
        seen.append(time.time() - t0 if found else float('nan'))
        process.kill()
        process.wait()
    graph.close()
    print(_row(f'a new node listed by the daemon ({n})', seen))
    return {'nodes': n, **_stats(seen)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--calls', type=int, default=5, help='calls of each command per row')
    p.add_argument('--hogs', type=int, nargs='+', default=[0, 2],
                   help='numbers of CPU hogs to run the calls beside (default: 0 2)')
    p.add_argument('--phases', type=int, default=5, help='fresh processes for the phases')
    p.add_argument('--new-nodes', type=int, default=10, help='fresh nodes for the last row')
    p.add_argument('--no-daemon', action='store_true', help='add rows with --no-daemon')
    p.add_argument('--json', type=Path, help='also write the figures to this JSON file')
    p.add_argument('--role', nargs='+', help=argparse.SUPPRESS)
    opts = p.parse_args()
    if opts.role:
        _phases_role() if opts.role[0] == 'phases' else _new_node_role(opts.role[1])
        return

    from mrfob_tools.bringup import Bringup
    from mrfob_tools.processes import CpuHogs
    from mrfob_tools.ros_domains import claim_domain_ids

    given = os.environ.get('ROS_DOMAIN_ID', '').strip()
    with contextlib.nullcontext() if given else claim_domain_ids(1) as claim:
        os.environ['ROS_DOMAIN_ID'] = given or str(claim.ids[0])
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                                text=True).stdout.strip()
        print(f'commit {commit}, {os.cpu_count()} cores, '
              f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} '
              f'ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}, '
              f'load average {os.getloadavg()[0]:.2f} at start')
        with Bringup(output=lambda _line: None) as nodes:
            if not nodes.wait_ready(timeout=120.0):
                sys.exit('the four nodes did not come up within 120 s')
            _ros2('daemon', 'stop')
            seconds, result = _ros2('param', 'get', '/controller', 'J_r', '--timeout', '10')
            if result.returncode != 0:
                sys.exit(f'ros2 param get failed: {result.stderr!r}')
            value = result.stdout.split(': ')[1].strip()
            print(_row('first call (starts the daemon): param get', [seconds]))
            figures = {'calls': opts.calls, 'first_call_s': seconds, 'loads': []}
            for hogs in opts.hogs:
                with CpuHogs(hogs, seconds=600.0):
                    time.sleep(1.0)  # the hogs have the cores
                    load = {'hogs': hogs, 'load_average': os.getloadavg()[0]}
                    print(f'{hogs} CPU hogs, load average {load["load_average"]:.2f}; '
                          'daemon running:')
                    load['daemon'] = _print_calls(_calls(opts.calls, value))
                    if opts.no_daemon:
                        print(f'{hogs} CPU hogs, --no-daemon:')
                        load['no_daemon'] = _print_calls(
                            _calls(opts.calls, value, ('--no-daemon',)))
                    load['floor'] = _floor(opts.calls)
                    figures['loads'].append(load)
            figures['phases'] = _phases(opts.phases)
            figures['new_node'] = _new_nodes(opts.new_nodes)
            _ros2('daemon', 'stop')
        print(f'load average {os.getloadavg()[0]:.2f} at the end')
    if opts.json:
        opts.json.write_text(json.dumps(figures, indent=1, default=float))


if __name__ == '__main__':
    main()
