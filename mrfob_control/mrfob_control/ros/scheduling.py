"""Real-time scheduling of a node's process: SCHED_FIFO priority and CPU affinity (Linux).

Why: at 2 kHz the control period (0.5 ms) is shorter than the time slice the default
scheduler (SCHED_OTHER) may give another process, so any other job on a 2-core machine delays
ticks past their period (rcl then skips them). A fixed SCHED_FIFO priority makes the node's
threads pre-empt normal processes, and pinning the controller and the simulation to different
cores keeps them from pre-empting each other: the practice of ros2_control's controller manager
(``thread_priority``, ``cpu_affinity``) and of realtime_tools. Figures in docs/realtime.md.

The setting is process-wide: it is applied to every thread the process has (the DDS
receive and event threads included, since they deliver the states), and threads created later
inherit it from their creator. Plain ``os`` calls, usable from any process;
:func:`apply_scheduling` applies a node's ``sched_priority`` and ``cpu_affinity`` parameters
(declared by every node from ``mrfob_control.schema.SCHEDULING``) and logs through the node.
"""

from __future__ import annotations

from collections.abc import Iterable
import os

__all__ = ['SchedulingError', 'apply_scheduling', 'parse_cpu_list', 'set_process_scheduling']

MAX_PRIORITY = 99


class SchedulingError(OSError):
    """The scheduling request could not be applied (reason in the message)."""


def parse_cpu_list(text: str) -> list[int]:
    """CPU numbers from a list in taskset's form: ``'1'``, ``'0,2-3'`` (ValueError if not)."""
    cpus = []
    try:
        for part in text.split(','):
            first, _, last = part.strip().partition('-')
            lo, hi = int(first), int(last or first)
            if lo < 0 or hi < lo:
                raise ValueError(part)
            cpus.extend(range(lo, hi + 1))
    except ValueError:
        msg = f"cpu_affinity = {text!r} is not a CPU list such as '1' or '0,2-3'"
        raise ValueError(msg) from None
    return cpus


def _threads() -> list[int]:
    try:
        return [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:  # no procfs: the calling thread only
        return [0]


def set_process_scheduling(priority: int = 0, cpus: Iterable[int] | None = None) -> str:
    """Give every thread of this process SCHED_FIFO ``priority`` (0: leave) and ``cpus``.

    Returns a one-line description of what was applied. Raises ValueError for an invalid
    request (priority outside 0..99, a CPU this machine does not have) and SchedulingError
    when the OS refuses it (SCHED_FIFO needs root, CAP_SYS_NICE or an rtprio limit).
    """
    if not 0 <= int(priority) <= MAX_PRIORITY:
        msg = f'sched_priority = {priority} is outside 0..{MAX_PRIORITY}'
        raise ValueError(msg)
    cpu_set = None if cpus is None else {int(c) for c in cpus}
    if cpu_set is not None:
        available = os.sched_getaffinity(0)
        if not cpu_set or not cpu_set <= available:
            msg = (f'cpu_affinity = {sorted(cpu_set)} is not a non-empty subset of the CPUs '
                   f'this process may use {sorted(available)}')
            raise ValueError(msg)
    threads = _threads()
    try:
        for tid in threads:
            try:
                if priority:
                    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(int(priority)))
                if cpu_set is not None:
                    os.sched_setaffinity(tid, cpu_set)
            except ProcessLookupError:
                continue  # that thread ended meanwhile; the others still get the setting
    except PermissionError as exc:
        msg = (f'not permitted to set {"SCHED_FIFO" if priority else "the CPU affinity"} '
               f'({exc.strerror}); run as root, grant CAP_SYS_NICE, or raise the rtprio limit '
               '(ulimit -r / limits.conf)')
        raise SchedulingError(msg) from exc
    done = ([f'SCHED_FIFO priority {priority}'] if priority else []) + (
        [f'CPUs {sorted(cpu_set)}'] if cpu_set is not None else [])
    return (', '.join(done) + f' on {len(threads)} thread(s)') if done else 'unchanged'


def apply_scheduling(node, priority: int, cpus) -> None:
    """Apply a node's ``sched_priority`` and ``cpu_affinity`` values to its process.

    Both are read-only start-up settings and process-wide: with several nodes in one process,
    the last one built decides. An invalid request raises ValueError (the node does not
    start); one the OS refuses (no permission for SCHED_FIFO) is logged as a warning and the
    node runs with the default scheduling, as ros2_control's controller manager does.
    ``cpus`` is a CPU list string, or the integer / integer list YAML makes of ``1``/``[0, 1]``.
    """
    if isinstance(cpus, (int, list, tuple)) or hasattr(cpus, 'tolist'):
        cpus = ','.join(str(c) for c in ([cpus] if isinstance(cpus, int) else list(cpus)))
    if not isinstance(cpus, str):
        msg = f'cpu_affinity = {cpus!r} is not a CPU list such as 1, [0, 1] or "0,2-3"'
        raise ValueError(msg)
    if not priority and not cpus:
        return
    try:
        done = set_process_scheduling(priority, parse_cpu_list(cpus) if cpus else None)
    except SchedulingError as exc:
        node.get_logger().warn(f'sched_priority/cpu_affinity not applied: {exc}')
        return
    node.get_logger().info(f'scheduling: {done}')
