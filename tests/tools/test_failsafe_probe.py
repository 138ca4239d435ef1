"""The fail-safe probe's wait for a clean loop (mrfob_tools.failsafe.Probe.clean_for).

After a restart of the actuator, the states it sent before it stopped are recent and clean;
counted, they passed for the restarted loop before the new actuator ran, and a kill timed from
there measured the actuator's start-up (1.1-2.6 s) as its reaction.
"""

from __future__ import annotations

import time

from mrfob_tools.failsafe import Probe

PERIOD_NS = 500_000  # 2 kHz


def _probe(rows) -> Probe:
    """Return a Probe holding ``rows`` whose spin looks at its condition once (no ROS)."""
    probe = Probe.__new__(Probe)
    probe.rows = rows
    probe.spin_until = lambda cond, timeout: cond()
    return probe


def _states(t0_ns: int, t1_ns: int, flag: bool = False) -> list[tuple]:
    """Rows received every 0.5 ms over [t0, t1): (received, published, flags, tau_m, latency)."""
    return [(t, t, flag, False, 0.0 if flag else 1.0, 2e-4)
            for t in range(t0_ns, t1_ns, PERIOD_NS)]


def test_clean_needs_the_whole_window_after_since():
    now = time.time_ns()
    old = _states(now - 3_000_000_000, now - 100_000_000)  # the old actuator, clean to 0.1 s ago
    assert _probe(old).clean_for(1.0)
    assert not _probe(old).clean_for(1.0, since_ns=now - 200_000_000)
    restarted = old + _states(now - 20_000_000 - 1_000_000_000, now)  # 1.02 s of new states
    assert _probe(restarted).clean_for(1.0, since_ns=now - 1_010_000_000)
    assert not _probe(restarted).clean_for(1.0, since_ns=now - 900_000_000)


def test_a_flag_in_the_window_or_silence_is_not_clean():
    now = time.time_ns()
    flagged = _states(now - 2_000_000_000, now - 500_000_000) + _states(
        now - 500_000_000, now, flag=True)
    assert not _probe(flagged).clean_for(1.0)
    assert _probe(flagged).clean_for(1.0, flags=(3,))  # environment_lost only: none of those
    silent = _states(now - 5_000_000_000, now - 1_500_000_000)  # nothing for 1.5 s
    assert not _probe(silent).clean_for(1.0)
