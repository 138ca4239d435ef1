"""The /diagnostics status of a real-time plant node (the actuator, the arm).

Both plants report the same timing figures (states per second, real-time factor, overruns,
the longest gap between commands, the cuts in force) and warn once when they fall behind
wall time; each adds its own figures (the actuator its environment gaps, the arm its contact).
"""

from __future__ import annotations

from collections.abc import Callable
import time

from mrfob_control.ros.diagnostics import OK, Status, WARN

__all__ = ['plant_status']


def plant_status(node, extra: Callable[[int], dict], cut: str | None) -> list[Status]:
    """Return the plant's status: the common figures, then ``extra(now_ns)``.

    ``node`` carries ``rate`` (RateMeter), ``command_gaps`` (GapMeter), ``driver`` (with its
    PlantClock and ``timed_out``), ``period``, ``catch_up_limit``, ``writer_deaths`` and
    ``behind_warned``; ``cut`` names the zero-torque cut in force ('command timeout'), or None.
    """
    rate, _, _ = node.rate.take()
    clock = node.driver.clock
    if not clock.started:
        return [Status(WARN, 'plant', 'not started', {})]
    now_ns = time.time_ns()
    rtf, overruns = clock.take(now_ns)
    values = {'states per second': rate, 'nominal rate [Hz]': 1.0 / node.period,
              'longest command gap [s]': node.command_gaps.take(now_ns),
              'longest command gap ever [s]': node.command_gaps.longest,
              'real-time factor': rtf, 'overruns': overruns,
              'overruns total': clock.overruns, 'time lost [s]': clock.lost_ns * 1e-9,
              'most RK4 steps in one tick': clock.max_steps,
              'command timeout': node.driver.timed_out,
              'writer deaths': node.writer_deaths, **extra(now_ns)}
    if overruns:
        if not node.behind_warned:
            node.get_logger().warn(
                f'the plant fell behind wall time: {overruns} tick(s) came more than '
                f'catch_up_limit = {node.catch_up_limit} s late, '
                f'{clock.lost_ns * 1e-9:.3f} s lost so far; real-time factor '
                f'{rtf:.3f} over the last second (reported once; see /diagnostics)')
            node.behind_warned = True
        return [Status(WARN, 'plant', f'fell behind wall time ({overruns} overruns)', values)]
    if cut:
        return [Status(WARN, 'plant', f'{cut}: applying 0 N m', values)]
    return [Status(OK, 'plant', 'running', values)]
