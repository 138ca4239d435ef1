"""Whether the writers of an input are alive: their processes, as the platform reports them.

A fail-safe must cut the torque when the controller dies and never when it only runs late.
Silence alone cannot tell the two apart (a command timeout fires on a starved but healthy
controller), and DDS liveliness, asserted by a thread of the writer's middleware, lapses on a
loaded machine just the same (``issues show 28``: 167 false cuts in 3 minutes); taking its
event also deadlocks this rmw (rmw_fastrtps 8.4: ``RMWSubscriptionEvent::take_event`` against
the listener's ``on_liveliness_changed``, each waiting for the other's mutex; the node froze
with the last torque applied). The process of a writer on this host is better evidence: a
Fast DDS endpoint GUID carries its host id (bytes 2-3) and the low 16 bits of its process id
(bytes 4-5), so :class:`WriterProcesses` learns the processes of a topic's writers from the
graph (every ``refresh`` seconds: a graph query costs a few hundred microseconds) and checks
them when asked (a read of ``/proc/<pid>/stat`` each, every few milliseconds): a writer process
that is gone is a death, however loaded the machine; a stalled one (SIGSTOP, starved) is
alive, and is left to the timeouts. Writers on other hosts give no such evidence either way.
"""

from __future__ import annotations

import os
import time

__all__ = ['WriterProcesses', 'own_host_id']

_HOST, _PID = slice(2, 4), slice(4, 6)


def _gid(info) -> bytes:
    return bytes(info.endpoint_gid)


def own_host_id(node, topic: str) -> bytes | None:
    """Return the host id in the GUIDs of this process's endpoints (``node``'s on ``topic``)."""
    me = os.getpid() & 0xFFFF
    for infos in (node.get_publishers_info_by_topic(topic),
                  node.get_subscriptions_info_by_topic(topic)):
        for info in infos:
            gid = _gid(info)
            if int.from_bytes(gid[_PID], 'little') == me:
                return gid[_HOST]
    return None


_PF_EXITING = 0x4  # the kernel's task flag: do_exit has begun
_SIGKILL_BIT = 1 << (9 - 1)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs: not gone, not a zombie, not already dying.

    A SIGKILL is certain death from the moment kill() returns, yet the process becomes a
    zombie only once every one of its threads has run its exit (a node with its DDS threads:
    0.2 ms idle, up to 25 ms beside eight nice-19 CPU hogs). So a pending SIGKILL
    (/proc/<pid>/stat field 31, the main thread's pending signals: the kernel adds SIGKILL to
    every thread's at once) or the exiting flag (field 9) counts as dead already
    (tests/control/test_writer_processes.py: dead when kill() returns).
    """
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            fields = f.read().rsplit(b')', 1)[1].split()
        return not (fields[0] in (b'Z', b'X') or int(fields[6]) & _PF_EXITING
                    or int(fields[28]) & _SIGKILL_BIT)
    except (OSError, IndexError, ValueError):
        return False


def _start_time(pid: int) -> str | None:
    """Return a process's start time (/proc/<pid>/stat field 22), None if it does not exist."""
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b')', 1)[1].split()[19].decode()
    except (OSError, IndexError):
        return None


def _candidates(pid16: int) -> list[int]:
    """Live processes whose id has these low 16 bits (one, where pid_max <= 65536)."""
    try:
        with open('/proc/sys/kernel/pid_max') as f:
            pid_max = int(f.read())
    except (OSError, ValueError):
        pid_max = 1 << 22
    return [p for p in range(pid16, pid_max + 1, 1 << 16) if p and os.path.exists(f'/proc/{p}')]


class WriterProcesses:
    """The local writer processes of ``topic`` (see the module docstring)."""

    def __init__(self, node, topic: str, refresh: float = 0.25, check: float = 0.002) -> None:
        self._node = node
        self._check_ns = int(check * 1e9)
        self._checked_ns = 0
        self._dead = False
        self.topic = node.resolve_topic_name(topic)
        self._refresh_ns = int(refresh * 1e9)
        self._next_ns = 0
        self._host: bytes | None = None
        self._me = os.getpid()
        self.local: dict[bytes, tuple[int, str]] = {}  # endpoint gid -> (pid, start time)
        self.remote = 0  # writers on other hosts (no evidence of their death here)

    def _learn(self) -> None:
        node = self._node
        if self._host is None:
            self._host = own_host_id(node, self.topic)
        infos = node.get_publishers_info_by_topic(self.topic)
        local, remote = {}, 0
        for info in infos:
            gid = _gid(info)
            if self._host is None or gid[_HOST] != self._host:
                remote += 1
                continue
            known = self.local.get(gid)
            if known is not None:
                # The same process still (a pid reused by another one would differ)?
                local[gid] = known if _start_time(known[0]) == known[1] else (0, None)
                continue
            pid16 = int.from_bytes(gid[_PID], 'little')
            if pid16 == self._me & 0xFFFF:
                local[gid] = (self._me, _start_time(self._me))
                continue
            found = _candidates(pid16)
            if not found:  # on this host and no such process: a dead writer still in the graph
                local[gid] = (0, None)
            elif len(found) == 1:
                local[gid] = (found[0], _start_time(found[0]))
            else:  # an ambiguous id (pid_max > 65536, several matches): no evidence
                remote += 1
        self.local, self.remote = local, remote

    def refresh(self) -> None:
        """Re-read the writers from the graph if ``refresh`` has passed."""
        now = time.monotonic_ns()
        if now >= self._next_ns:
            self._next_ns = now + self._refresh_ns
            self._learn()

    def all_dead(self) -> bool:
        """Whether every writer is known and its process gone (False: alive or unknown).

        The processes are looked at every ``check`` seconds at most (a read of
        /proc/<pid>/stat each, which also tells an exited but unreaped process).
        """
        now = time.monotonic_ns()
        if now - self._checked_ns < self._check_ns:
            return self._dead
        self._checked_ns = now
        self._dead = bool(self.local) and not self.remote and not any(
            pid == self._me or (pid and _alive(pid)) for pid, _start in self.local.values())
        return self._dead
