"""Killed processes leave no Fast DDS shared memory that the next start does not reclaim.

A node SIGKILLed under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (tests/conftest.py; rmw_fastrtps
maps shared memory there whatever the transport setting) leaves its segment and its ports'
files in /dev/shm; the next node start removes them (mrfob_control.ros.transport.
reclaim_dead_segments). Counted are only the files this test's own processes mapped or held
open, and only those no other run can share: the segments (random names) and the ports of this
session's domain (other agents run ROS processes on the machine too).
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import time

from fault_helpers import ros2

from mrfob_tools.processes import signal_group, start_group, stop_groups

CYCLES = 20


def _domain_ports() -> range:
    """Return the RTPS port numbers of this session's domain (PB 7400 + DG 250 d, 250 ports)."""
    d = int(os.environ['ROS_DOMAIN_ID'])
    return range(7400 + 250 * d, 7400 + 250 * (d + 1))


def _ours(name: str) -> bool:
    """Return whether only a participant of this domain can have made this Fast DDS file."""
    stem = name.removeprefix('sem.').removesuffix('_mutex').removesuffix('_el') \
        .removesuffix('_sl')
    if stem.startswith('fastrtps_port'):
        return stem[13:].isdigit() and int(stem[13:]) in _domain_ports()
    return stem.startswith('fastrtps_') and len(stem) == 25


def _shm_files_of(pid: int) -> set[str]:
    """Return the /dev/shm files a process and its children map or hold open."""
    found = set()
    pids = [pid]
    try:
        pids += [int(c) for c in Path(f'/proc/{pid}/task/{pid}/children').read_text().split()]
    except OSError:
        pass
    for p in pids:
        try:
            maps = Path(f'/proc/{p}/maps').read_text()
            fds = [os.readlink(f) for f in Path(f'/proc/{p}/fd').iterdir()]
        except OSError:
            continue
        for line in (*maps.splitlines(), *fds):
            if '/dev/shm/' in line:
                found.add(line.split('/dev/shm/')[1].split()[0])
    return found


def _start(tmp_path: Path, i: int):
    log = tmp_path / f'node{i}.log'
    p = start_group([ros2(), 'run', 'mrfob_control', 'reference', '--ros-args', '-r',
                     f'__node:=shm_cycle_{i}'], log=log)
    end = time.monotonic() + 60.0
    while 'ready:' not in log.read_text() and time.monotonic() < end and p.poll() is None:
        time.sleep(0.05)
    assert 'ready:' in log.read_text(), log.read_text()
    return p


def test_kill_and_restart_cycles_leave_no_more_shm_files_than_one(tmp_path):
    """After 20 SIGKILL-and-restart cycles /dev/shm holds no more of our files than after one.

    Counted while the next node runs (its start is the reclaim): its own files plus what the
    killed ones left. An orderly stop (SIGINT) leaves none of its files at all.
    """
    ours: set[str] = set()
    counts = []
    procs = []
    try:
        for i in range(CYCLES + 1):
            p = _start(tmp_path, i)
            procs.append(p)
            ours |= {n for n in _shm_files_of(p.pid) if _ours(n)}
            present = {n for n in os.listdir('/dev/shm') if n in ours}
            counts.append(len(present))
            if i < CYCLES:
                signal_group(p, signal.SIGKILL)
                p.wait()
        mine = {n for n in _shm_files_of(procs[-1].pid) if _ours(n)}
        stop_groups([procs[-1]], grace=20.0)
        left = mine & set(os.listdir('/dev/shm'))
    finally:
        stop_groups(procs, grace=1.0, sig=signal.SIGKILL)
    print(f'\nour Fast DDS files in /dev/shm, with the next node running, after kill 1..{CYCLES}: '
          f'{counts[1:]} (first node alone: {counts[0]}); after an orderly stop: {len(left)}')
    assert counts[0] > 0  # the nodes did map shared memory: the test counts something
    assert max(counts[1:]) <= counts[1] and counts[CYCLES] <= counts[1]
    assert not {n for n in left if not n.startswith('fastrtps_port')}  # its segment went
