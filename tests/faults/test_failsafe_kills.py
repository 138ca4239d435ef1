"""SIGKILL the controller, then the environment, twice each: zero torque within a bound.

The kill-to-zero-torque path of benchmarks/bench_failsafe.py on a small count: the four nodes as
``ros2 run`` processes at 2 kHz with the validation presets and the nodes' default transport
(UDP only), the default discovery range (under LOCALHOST rmw_fastrtps adds shared memory
itself, which can block a send to a dead peer for ~1 s: tests/faults/test_killed_nodes.py
allows for that). The delay is kill -> the first actuator_state *received* with the flag and
tau_m = 0, so a send blocked behind the dead peer would show.

Two paths cut the torque: the actuator watches the processes of its inputs' writers on this
host (``watch_writers``: a dead writer's process is known at the next tick), and its timeouts
(``command_timeout``, ``environment_timeout``) catch whatever that does not (a stalled
writer, one on another host). Each is tested alone, in turn on one stack: the process watch
with both timeouts raised to 1 s, then the timeouts with the watch off.
"""

from __future__ import annotations

import os
import sys

from mrfob_sim.schemas import actuator_schema
from mrfob_tools.failsafe import run_kill_phases
import pytest

pytestmark = pytest.mark.serial  # zero torque within a real-time bound after a kill

KILLS = 2  # per node and path: a check; the benchmark's 30 per row give the figures
# The margin covers a loaded CI machine; a shared-memory stall (~1000 ms) and a raised 1 s
# timeout stay far outside it (benchmarks/bench_failsafe.py measures the delays).
MARGIN = 0.1  # s
WATCH_BOUND = 0.0  # s: the process watch needs no timeout (the next tick sees the death)
TIMEOUTS = {'controller': 'command_timeout', 'environment': 'environment_timeout'}


def _default(name: str) -> float:
    return actuator_schema(['joint1'])[name].default


@pytest.fixture
def subnet_env(monkeypatch):
    """Return this session's environment with the default discovery range (nodes and probe)."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    monkeypatch.delenv('FASTDDS_BUILTIN_TRANSPORTS', raising=False)
    return {**os.environ, 'PYTHONUNBUFFERED': '1'}


# Each path alone, one after the other on one stack (only the actuator restarts between them).
PATHS = {'process': {'actuator': ['command_timeout:=1.0', 'environment_timeout:=1.0']},
         'timeout': {'actuator': ['watch_writers:=false']}}


def test_a_killed_node_means_zero_torque_within_its_bound_plus_margin(tmp_path, subnet_env):
    """Every kill is flagged at 0 N m, each within 100 ms (the timeout path: its timeout + it).

    The controller, then the environment, for each path.
    """
    results = run_kill_phases(PATHS, ('controller', 'environment'), KILLS, tmp_path,
                              subnet_env, seed=3, health_seconds=0.0,
                              log=lambda line: print(line, file=sys.stderr))
    assert list(results) == list(PATHS)
    for path, by_node in results.items():
        for node, r in by_node.items():
            name, bound = ('watch_writers', WATCH_BOUND) if path == 'process' else (
                TIMEOUTS[node], _default(TIMEOUTS[node]))
            print(f'\n{path} path, {node} SIGKILL x{KILLS}: flagged after '
                  f'{[round(d, 1) for d in r["delays"]]} ms ({name} {bound * 1e3:g} ms)')
            assert r['misses'] == 0, (path, node)
            assert len(r['delays']) == KILLS, (path, node)
            assert max(r['delays']) <= (bound + MARGIN) * 1e3, (path, node, r['delays'])
