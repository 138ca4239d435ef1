"""Node plumbing in mrfob_control.ros: DDS transport, dead processes' shared memory, gap meter."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import shutil
import time

from mrfob_control.ros.transport import choose_transport, reclaim_dead_segments
from mrfob_tools.processes import start_group, stop_groups
import pytest


def test_udp_only_unless_the_user_configured_fast_dds():
    """No setting: UDPv4 is set; the user's variable, profiles file or RMW is left alone."""
    env: dict[str, str] = {}
    assert choose_transport(env) == 'FASTDDS_BUILTIN_TRANSPORTS=UDPv4 (default)'
    assert env == {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    for mine in ({'FASTDDS_BUILTIN_TRANSPORTS': 'SHM'},
                 {'FASTRTPS_DEFAULT_PROFILES_FILE': '/x.xml'},
                 {'FASTDDS_DEFAULT_PROFILES_FILE': '/x.xml'}):
        env = dict(mine)
        assert choose_transport(env).endswith('(yours)')
        assert env == mine
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'localhost'}
    assert choose_transport(env).startswith('shared memory and UDP (ROS_AUTOMATIC_DISCOVERY')
    env = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    assert choose_transport(env) is None and env == {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}


def test_reclaim_removes_the_files_of_dead_processes_only(tmp_path):
    """Unheld settled locks go with their segment or port; held or fresh ones and others stay."""
    def make(*names, age=10.0):
        for n in names:
            (tmp_path / n).write_bytes(b'')
            os.utime(tmp_path / n, (time.time() - age, time.time() - age))

    dead, live, fresh = 'fastrtps_0123456789abcdef', 'fastrtps_fedcba9876543210', \
        'fastrtps_00000000000000aa'
    make(dead, f'{dead}_el', live, f'{live}_el')
    make(fresh, f'{fresh}_el', age=0.0)  # being created: Fast DDS locks it right after
    make('fastrtps_port7411', 'fastrtps_port7411_el', 'sem.fastrtps_port7411_mutex')
    make('fastrtps_port7413', 'fastrtps_port7413_el', 'fastrtps_port7413_sl',
         'sem.fastrtps_port7413_mutex')
    others = ['sem.mp-abc', 'lttng-ust-wait-6', 'fastrtps_port9999', 'fastrtps_shm_x_el']
    make(*others)
    held = [os.open(tmp_path / n, os.O_RDONLY) for n in (f'{live}_el', 'fastrtps_port7413_sl')]
    try:
        for fd in held:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a live participant holds it
        assert reclaim_dead_segments(tmp_path) == 5
    finally:
        for fd in held:
            os.close(fd)
    assert sorted(os.listdir(tmp_path)) == sorted(
        [live, f'{live}_el', fresh, f'{fresh}_el', 'fastrtps_port7413', 'fastrtps_port7413_el',
         'fastrtps_port7413_sl', 'sem.fastrtps_port7413_mutex', *others])
    assert reclaim_dead_segments(tmp_path / 'missing') == 0


def _shm_segments_of(pid: int) -> set[str]:
    """Fast DDS shared-memory segments a process or its children map."""
    found = set()
    for p in [pid, *_children(pid)]:
        try:
            maps = Path(f'/proc/{p}/maps').read_text()
        except (FileNotFoundError, ProcessLookupError):
            continue
        found |= {ln.split('/dev/shm/')[1] for ln in maps.splitlines()
                  if '/dev/shm/fastrtps_' in ln and '_port' not in ln}
    return found


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f'/proc/{pid}/task/{pid}/children').read_text().split()]
    except (FileNotFoundError, ProcessLookupError):
        return []


@pytest.mark.ros
@pytest.mark.parametrize(('user', 'shm'), [(None, False), ('DEFAULT', True)])
@pytest.mark.parametrize(('run', 'needle'), [
    (['mrfob_control', 'reference'], 'ready:'),
    (['mrfob_tools', 'record', '-o', 'BAG'], 'recording to'),  # took Fast DDS's default before
])
def test_a_ros2_run_node_maps_no_shared_memory_by_default(tmp_path, user, shm, run, needle):
    """A node or the recorder: no SHM segment by default; Fast DDS's DEFAULT if the user asks."""
    ros2 = shutil.which('ros2')
    if ros2 is None:
        pytest.fail('no `ros2` on PATH (run through scripts/in_env)', pytrace=False)
    env = {k: v for k, v in os.environ.items() if k != 'FASTDDS_BUILTIN_TRANSPORTS'}
    if user:
        env['FASTDDS_BUILTIN_TRANSPORTS'] = user
    env['PYTHONUNBUFFERED'] = '1'
    # The default range: under LOCALHOST (tests/conftest.py) rmw_fastrtps maps SHM itself.
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    log = tmp_path / 'node.log'
    args = [str(tmp_path / 'bag') if a == 'BAG' else a for a in run]
    p = start_group([ros2, 'run', *args, '--ros-args', '-r',
                     f'__node:=transport_probe_{user or "default"}'], log=log, env=env)
    try:
        end = time.monotonic() + 60.0
        while needle not in log.read_text() and time.monotonic() < end:
            time.sleep(0.1)
        assert needle in log.read_text(), log.read_text()
        assert bool(_shm_segments_of(p.pid)) == shm
    finally:
        stop_groups([p], grace=10.0)


def test_gap_meter_reports_the_longest_gap_per_window_and_ever():
    """Arrivals at 0, 1, 5 ms: 4 ms; a window with no arrival counts the open gap."""
    from mrfob_control.ros.diagnostics import GapMeter

    g = GapMeter()
    assert g.take(0) == 0.0  # nothing yet
    for t_ms in (0, 1, 5):
        g.arrive(t_ms * 1_000_000)
    assert g.take(6_000_000) == pytest.approx(0.004)
    g.arrive(7_000_000)
    assert g.take(8_000_000) == pytest.approx(0.002)
    assert g.take(30_000_000) == pytest.approx(0.023)  # silence since 7 ms
    assert g.longest == pytest.approx(0.023)


def test_spin_nodes_freezes_what_start_up_made_while_it_spins(ros):
    """Start-up objects are frozen while the nodes spin (a full pass skips them), then not."""
    import gc

    from mrfob_control.ros.runner import spin_nodes
    from rclpy.node import Node

    node = ros.add(Node('freeze_probe', context=ros.context))
    during = []
    gc.unfreeze()  # the harness freezes as spin_nodes does: start from nothing frozen
    assert gc.get_freeze_count() == 0
    spin_nodes([node], until=lambda: during.append(gc.get_freeze_count()) or len(during) > 2,
               timeout_sec=0.01, context=ros.context)
    # The modules and the node, at least: tens of thousands of objects in a test process.
    assert min(during) > 10_000 and gc.get_freeze_count() == 0
