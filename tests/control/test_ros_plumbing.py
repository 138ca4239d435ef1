"""Node plumbing in mrfob_control.ros: the default DDS transport and the arrival-gap meter."""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import time

from mrfob_control.ros.transport import choose_transport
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
def test_a_ros2_run_node_maps_no_shared_memory_by_default(tmp_path, user, shm):
    """`ros2 run` reference: no SHM segment by default; Fast DDS's DEFAULT if the user asks."""
    ros2 = shutil.which('ros2')
    if ros2 is None:
        pytest.fail('no `ros2` on PATH (run through scripts/in_env)', pytrace=False)
    env = {k: v for k, v in os.environ.items() if k != 'FASTDDS_BUILTIN_TRANSPORTS'}
    if user:
        env['FASTDDS_BUILTIN_TRANSPORTS'] = user
    env['PYTHONUNBUFFERED'] = '1'
    # The default range: under LOCALHOST (tests/conftest.py) rmw_fastrtps maps SHM itself.
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    log = tmp_path / 'reference.log'
    p = start_group([ros2, 'run', 'mrfob_control', 'reference', '--ros-args', '-r',
                     f'__node:=transport_probe_{user or "default"}'], log=log, env=env)
    try:
        end = time.monotonic() + 60.0
        while 'ready:' not in log.read_text() and time.monotonic() < end:
            time.sleep(0.1)
        assert 'ready:' in log.read_text(), log.read_text()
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
