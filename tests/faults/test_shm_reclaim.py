"""Killed processes leave no Fast DDS shared memory that the next start does not reclaim.

A node SIGKILLed under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (tests/conftest.py; rmw_fastrtps
maps shared memory there whatever the transport setting) leaves its segment and its ports'
files in /dev/shm; the next node start removes them (mrfob_control.ros.transport.
reclaim_dead_segments). Counted are only the files this test's own processes owned (held the
lock of) and no other process can make: other agents run ROS processes on the machine, and
other tests of this session have participants in the same domain.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import signal
import time

from fault_helpers import ros2

from mrfob_tools.processes import signal_group, start_group, stop_groups

CYCLES = 20


def _own_shm_files(pid: int) -> set[str]:
    """Return the Fast DDS files a process (or its children) owns: those whose lock it holds.

    Fast DDS holds a lock file open (``<name>_el`` or ``_sl``) for its own segment and for each
    port it listens on; the files of other participants it maps (their segments, the ports it
    writes to) are theirs, and other tests of this session have participants in the domain too.
    """
    pids = [pid]
    try:
        pids += [int(c) for c in Path(f'/proc/{pid}/task/{pid}/children').read_text().split()]
    except OSError:
        pass
    own = set()
    for p in pids:
        try:
            links = [os.readlink(f) for f in Path(f'/proc/{p}/fd').iterdir()]
        except OSError:
            continue
        for link in links:
            name = link.rpartition('/dev/shm/')[2]
            if link.startswith('/dev/shm/fastrtps_') and name.endswith(('_el', '_sl')):
                own |= {name, name[:-3]}
                if name.startswith('fastrtps_port'):
                    own.add(f'sem.{name[:-3]}_mutex')
    return own


def _stem(name: str) -> str:
    return name.removeprefix('sem.').removesuffix('_mutex').removesuffix('_el') \
        .removesuffix('_sl')


def _attributable(name: str) -> bool:
    """Return whether only this test's processes can have made the file.

    A segment's name is random; a port of this session's domain (RTPS PB 7400 + DG 250 d) is
    used by no other run. The 70xx ports of LOCALHOST discovery are shared by every process on
    the machine: another run may open or take over one of ours, so they are not counted.
    """
    stem = _stem(name)
    if stem.startswith('fastrtps_port'):
        d = int(os.environ['ROS_DOMAIN_ID'])
        return stem[13:].isdigit() and 7400 + 250 * d <= int(stem[13:]) < 7400 + 250 * (d + 1)
    return len(stem) == len('fastrtps_') + 16


def _lock_held(name: str) -> bool:
    """Return whether a live process holds the lock of this file's segment or port."""
    stem = _stem(name)
    for lock in (Path('/dev/shm') / f'{stem}_el', Path('/dev/shm') / f'{stem}_sl'):
        try:
            fd = os.open(lock, os.O_RDONLY)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
        except OSError:
            return True
        finally:
            os.close(fd)
    return False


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
    killed ones left that no live process holds. An orderly stop (SIGINT) leaves none of its
    segment's files.
    """
    dead: set[str] = set()  # what the killed nodes owned
    counts = []  # per cycle: the running node's own files + what the killed ones left
    procs = []
    try:
        for i in range(CYCLES + 1):
            p = _start(tmp_path, i)
            procs.append(p)
            own = {n for n in _own_shm_files(p.pid) if _attributable(n)}
            left = {n for n in set(os.listdir('/dev/shm')) & (dead - own) if not _lock_held(n)}
            counts.append(len(own) + len(left))
            dead |= own
            if i < CYCLES:
                # Killed 1 s after its ready line: a lock younger than 0.5 s is left to the
                # start after next (transport._MIN_AGE), which makes the count wobble.
                time.sleep(1.0)
                signal_group(p, signal.SIGKILL)
                p.wait()
        mine = {n for n in _own_shm_files(procs[-1].pid) if _attributable(n)}
        stop_groups([procs[-1]], grace=20.0)
        left = {n for n in mine & set(os.listdir('/dev/shm')) if not _lock_held(n)}
    finally:
        stop_groups(procs, grace=1.0, sig=signal.SIGKILL)
    print(f'\nour Fast DDS files in /dev/shm, with the next node running, after kill 1..{CYCLES}: '
          f'{counts[1:]} (first node alone: {counts[0]}); after an orderly stop: {len(left)}')
    assert counts[0] > 0  # the nodes did map shared memory: the test counts something
    assert max(counts[1:]) <= counts[1] and counts[CYCLES] <= counts[1]
    # Its segment goes; a port file may stay while another participant of the domain (a test
    # of this session) still writes to it: Fast DDS reuses it by number.
    assert not {n for n in left if not _stem(n).startswith('fastrtps_port')}
