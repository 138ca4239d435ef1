"""Free ROS 2 domain ids, claimed with lock files so that concurrent runs never share one.

The protocol is that of the test suite (``tests/conftest.py``): domain id ``d`` is taken while
a process holds an exclusive ``flock`` on ``<tmp>/mrfob-ros-domains/<d>.lock``; the lock goes
with the process (or :meth:`DomainClaim.release`), so a killed run leaves nothing to clean up.
Test sessions and experiment runs on one machine therefore never pick the same domain. Ids
1..100 keep the DDS ports inside the range valid on Linux (0..101); the domain this process
runs in (``ROS_DOMAIN_ID``) is never handed out, since whoever set it by hand holds no lock.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
import fcntl
import os
from pathlib import Path
import tempfile
from typing import IO

__all__ = ['DOMAIN_IDS', 'DomainClaim', 'claim_domain_ids', 'lock_dir', 'use_own_domain']

DOMAIN_IDS = range(1, 101)


def lock_dir() -> Path:
    """Return the folder of the lock files (created if missing)."""
    path = Path(tempfile.gettempdir()) / 'mrfob-ros-domains'
    path.mkdir(parents=True, exist_ok=True)
    return path


@dataclass
class DomainClaim:
    """Domain ids held by this process until :meth:`release` (or the end of a ``with``)."""

    ids: list[int]
    _handles: list[IO] = field(default_factory=list, repr=False)

    def release(self) -> None:
        """Give the ids back (close the locked files)."""
        for handle in self._handles:
            handle.close()
        self._handles.clear()

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _current_domain() -> int | None:
    text = os.environ.get('ROS_DOMAIN_ID', '').strip()
    return int(text) if text.isdigit() else None


def claim_domain_ids(n: int, *, avoid: Iterable[int] = ()) -> DomainClaim:
    """Claim ``n`` free domain ids of :data:`DOMAIN_IDS`; RuntimeError if fewer are free.

    The search starts at an offset from the process id (as the test sessions do), so that
    processes starting together rarely contend for the same lock; ``avoid`` and this
    process's own ``ROS_DOMAIN_ID`` are skipped.
    """
    skip = set(avoid) | {_current_domain()}
    folder = lock_dir()
    start = os.getpid() % len(DOMAIN_IDS)
    claim = DomainClaim([])
    for offset in range(len(DOMAIN_IDS)):
        if len(claim.ids) == n:
            break
        domain = DOMAIN_IDS[(start + offset) % len(DOMAIN_IDS)]
        if domain in skip:
            continue
        handle = open(folder / f'{domain}.lock', 'w')  # noqa: SIM115 (held: the lock)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        claim.ids.append(domain)
        claim._handles.append(handle)
    if len(claim.ids) < n:
        claim.release()
        msg = (f'only {len(claim.ids)} of {n} ROS domain ids in {DOMAIN_IDS.start}..'
               f'{DOMAIN_IDS.stop - 1} are free (lock files in {folder})')
        raise RuntimeError(msg)
    return claim


def use_own_domain() -> DomainClaim:
    """Claim one free domain id and make it this process's: seen by no other run here.

    Sets ``ROS_DOMAIN_ID`` to it and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, and drops
    ``ROS_STATIC_PEERS`` and the deprecated ``ROS_LOCALHOST_ONLY`` (the range rules), for the
    nodes of this process and its children; call it before rclpy creates a context. The id is
    held until the claim is released or the process ends.
    """
    claim = claim_domain_ids(1)
    os.environ['ROS_DOMAIN_ID'] = str(claim.ids[0])
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    return claim
