"""The DDS transport the nodes use unless the user chose one: UDP, no shared memory.

Fast DDS's default pairs shared memory with UDP. After a peer dies (SIGKILL, a crash), a send
to it over shared memory can block for the port health check (about 1 s by default): the send
of the very state that says the torque was cut (docs/reliability.md, "Killed nodes"). So every
node starts with ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` (Fast DDS's own switch, read when the
participant is created) unless the user configured Fast DDS (that variable, an XML profiles
file) or another middleware. Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps
8.4 maps its shared-memory segments whatever the variable or an XML profile says (checked
with /proc/<pid>/maps): :func:`choose_transport` returns what is then in force, and
docs/reliability.md says what it costs. Nothing is printed, since a node's start-up output
stays its ready line.

Shared memory left behind. A process that stops in order removes its Fast DDS files; one that
is killed leaves its segment (``fastrtps_<16 hex>`` and its ``_el`` lock, 0.5 MB) and the files
of the ports it listened on (``fastrtps_port<N>``, ``_el``/``_sl``, ``sem.fastrtps_port<N>_mutex``)
in /dev/shm. Fast DDS reopens a port by its number, but never looks at another process's
segment again, so segments pile up over kills (61 -> 85 over 60 kills, issue 28).
:func:`reclaim_dead_segments` removes the files of every dead process, the rule of
``fastdds shm clean``: a file set whose lock no live process holds. Every node start
(:mod:`mrfob_control.ros.entry`), the recorder and the test session run it before their own
participant exists (docs/reliability.md, "Shared memory left behind").
"""

from __future__ import annotations

from collections.abc import MutableMapping
import fcntl
import os
from pathlib import Path
import re
import time

__all__ = ['DEFAULT_TRANSPORT', 'SHM_DIR', 'USER_SETTINGS', 'choose_transport',
           'reclaim_dead_segments']

DEFAULT_TRANSPORT = 'UDPv4'
# Any of these means the user has configured Fast DDS: leave the transports to them.
USER_SETTINGS = ('FASTDDS_BUILTIN_TRANSPORTS', 'FASTDDS_DEFAULT_PROFILES_FILE',
                 'FASTRTPS_DEFAULT_PROFILES_FILE')
SHM_DIR = Path('/dev/shm')  # where Fast DDS keeps its shared memory on Linux
# The lock files of a segment and of a port (Fast DDS's names, as `fastdds shm clean` reads them).
_SEGMENT_LOCK = re.compile(r'fastrtps_[0-9a-z]{16}_(el|sl)')
_PORT_LOCK = re.compile(r'fastrtps_port\d{1,5}_(el|sl)')
# [s] a lock file younger than this is left alone: Fast DDS creates it, then locks it (two
# calls in a row), and a participant starting at that moment must not lose it. Short: a node
# killed a second after its start is reclaimed by the next start
# (tests/faults/test_shm_reclaim.py); `fastdds shm clean` leaves no such margin at all.
_MIN_AGE = 0.5


def choose_transport(environ: MutableMapping[str, str] | None = None) -> str | None:
    """Set the nodes' default transport in ``environ`` (os.environ); return what is in force.

    Returns None when another RMW than Fast DDS is selected (nothing to set).
    """
    env = os.environ if environ is None else environ
    rmw = env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if not rmw.startswith('rmw_fastrtps'):
        return None
    for name in USER_SETTINGS:
        if env.get(name):
            return f'{name}={env[name]} (yours)'
    env['FASTDDS_BUILTIN_TRANSPORTS'] = DEFAULT_TRANSPORT
    if env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '').upper() == 'LOCALHOST':
        return ('shared memory and UDP (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: rmw_fastrtps '
                'adds shared memory itself)')
    return f'FASTDDS_BUILTIN_TRANSPORTS={DEFAULT_TRANSPORT} (default)'


def _held(path: Path) -> bool:
    """Whether a live process holds the lock file (Fast DDS locks it with flock while alive)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return True  # gone or unreadable: not ours to judge
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # also releases the lock, if it was taken
    return False


def reclaim_dead_segments(directory: Path | str = SHM_DIR) -> int:
    """Remove the Fast DDS shared-memory files of dead processes; return how many went.

    A segment's files (``fastrtps_<id>``, its lock) or a port's (``fastrtps_port<N>``, its
    locks, ``sem.fastrtps_port<N>_mutex``) go when every lock file of it is older than a moment
    and no process holds it: the rule of ``fastdds shm clean`` (which judges a port by each lock
    alone), written here because that command is a Python start-up of its own (about 0.3 s) on
    every node start. Files of live processes, and anything else in ``directory``, stay; an
    error (a file another process removed first) is skipped: a clean-up must never be what
    stops a start.
    """
    base = Path(directory)
    try:
        names = set(os.listdir(base))
    except OSError:
        return 0
    now = time.time()
    removed = 0
    candidates = {name[:-3]: bool(_PORT_LOCK.fullmatch(name)) for name in names
                  if _SEGMENT_LOCK.fullmatch(name) or _PORT_LOCK.fullmatch(name)}
    for data, is_port in sorted(candidates.items()):
        locks = [base / f'{data}{end}' for end in ('_el', '_sl') if f'{data}{end}' in names]
        try:
            if any(now - lock.stat().st_mtime < _MIN_AGE or _held(lock) for lock in locks):
                continue
        except OSError:
            continue
        for path in (base / data, *locks, *((base / f'sem.{data}_mutex',) if is_port else ())):
            try:
                path.unlink()
                removed += 1
            except OSError:
                pass
    return removed
