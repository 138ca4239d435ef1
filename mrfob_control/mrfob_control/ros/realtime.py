"""The real-time driver: the periodic work of every node of one process on one wall timer.

A real-time node registers its periodic callbacks here (:func:`every`) instead of creating an
rcl timer of its own. Callbacks of the same period share one rcl wall timer per context (one
process's composed nodes: plant, controller, the controller's watchdog), which runs them in
the order they were registered: with the EventsExecutor every timer fires through the
executor's timer thread, a wake-up and two thread hand-overs per timer and period, which the
nodes of a composed process would each pay at 2 kHz. ``benchmarks/bench_realtime.py``
measures the composed layout against one process per node.

rcl keeps the period: a callback that comes more than a period late skips the periods it
missed (no catch-up burst: the nodes integrate the time that really elapsed, and count what
they lost). The timer lives on the node of the group's first callback and moves to another
node of the group when that one stops, so the group runs under whatever executor spins its
nodes. A callback with an irregular schedule (:meth:`Periodic.delay`, the reference's
heartbeat) gets a timer of its own.
"""

from __future__ import annotations

from collections.abc import Callable
import weakref

__all__ = ['Periodic', 'every']


class Periodic:
    """One periodic callback of a node (see :func:`every`)."""

    def __init__(self, group: _Group | None, node, period_ns: int,
                 callback: Callable[[], None]) -> None:
        self._group = group
        self.node = node
        self.period_ns = int(period_ns)
        self.callback = callback
        self.fired = 0  # times the callback ran
        self._timer = None
        if group is None:  # a timer of its own
            self._timer = node.create_timer(self.period_ns * 1e-9, self._fire)

    def _fire(self) -> None:
        self.fired += 1
        self.callback()

    def delay(self, delay_ns: int) -> None:
        """Make the next call due ``delay_ns`` [ns] from now (a task of its own timer)."""
        if self._timer is None:
            msg = 'delay() needs every(..., shared=False): a shared timer keeps its period'
            raise RuntimeError(msg)
        self._timer.timer_period_ns = max(int(delay_ns), 1000)
        self._timer.reset()

    def cancel(self) -> None:
        """Stop calling back (the node is torn down)."""
        if self._timer is not None:
            self.node.destroy_timer(self._timer)
            self._timer = None
        if self._group is not None:
            self._group.remove(self)
            self._group = None


class _Group:
    """The callbacks of one period of one context, run by one rcl timer."""

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self.tasks: list[Periodic] = []
        self.timer = None
        self.owner = None

    def add(self, task: Periodic) -> None:
        self.tasks.append(task)
        if self.timer is None:
            self._home(task.node)

    def _home(self, node) -> None:
        self.owner = node
        self.timer = node.create_timer(self.period_ns * 1e-9, self._run)

    def remove(self, task: Periodic) -> None:
        if task in self.tasks:
            self.tasks.remove(task)
        if task.node is self.owner and all(t.node is not self.owner for t in self.tasks):
            self.owner.destroy_timer(self.timer)
            self.timer = self.owner = None
            if self.tasks:
                self._home(self.tasks[0].node)

    def _run(self) -> None:
        for task in tuple(self.tasks):
            task.fired += 1
            task.callback()


_GROUPS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # context -> {period: _Group}


def every(node, period: float, callback: Callable[[], None], shared: bool = True) -> Periodic:
    """Call ``callback()`` every ``period`` [s] of wall time; return the handle to cancel.

    The node's real-time tick. ``shared``: on the timer of the process's other callbacks of
    that period (one wake-up for all of them, in registration order); else on a timer of its
    own, whose next call :meth:`Periodic.delay` can move.
    """
    period_ns = round(period * 1e9)
    if period_ns <= 0:
        msg = f'period = {period} s must be > 0'
        raise ValueError(msg)
    if not shared:
        return Periodic(None, node, period_ns, callback)
    groups = _GROUPS.setdefault(node.context, {})
    group = groups.get(period_ns)
    if group is None:
        group = groups[period_ns] = _Group(period_ns)
    task = Periodic(group, node, period_ns, callback)
    group.add(task)
    return task
