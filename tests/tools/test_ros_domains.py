"""Free ROS domain ids: claimed with lock files, never handed out twice while held."""

from __future__ import annotations

import os

from mrfob_tools.ros_domains import claim_domain_ids, DOMAIN_IDS, lock_dir
import pytest


def test_this_process_holds_the_lock_of_its_own_domain():
    """The session's domain (per xdist worker: its own) is locked by this very process."""
    import fcntl

    own = int(os.environ['ROS_DOMAIN_ID'])
    assert own in DOMAIN_IDS
    with open(lock_dir() / f'{own}.lock', 'w') as other:  # a second open file: conflicts
        with pytest.raises(BlockingIOError):
            fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_claimed_ids_are_distinct_held_and_given_back():
    """Two claims never share an id nor take this session's domain; a released id is free."""
    own = int(os.environ['ROS_DOMAIN_ID'])  # claimed by tests/conftest.py for this session
    first = claim_domain_ids(4)
    try:
        assert len(set(first.ids)) == 4 and own not in first.ids
        assert all(i in DOMAIN_IDS for i in first.ids)
        with claim_domain_ids(3) as second:
            assert not set(second.ids) & {*first.ids, own}
    finally:
        first.release()
    again = claim_domain_ids(4)
    try:
        # The search starts at the same offset (from the pid): the given-back ids come first.
        assert again.ids == first.ids
    finally:
        again.release()


def test_asking_for_more_ids_than_are_free_fails_and_holds_none():
    """A claim of more ids than the range has raises naming the count and leaves all free."""
    with pytest.raises(RuntimeError, match=r'of 101 ROS domain ids in 1\.\.100 are free'):
        claim_domain_ids(len(DOMAIN_IDS) + 1)
    with claim_domain_ids(2) as claim:
        assert len(claim.ids) == 2
