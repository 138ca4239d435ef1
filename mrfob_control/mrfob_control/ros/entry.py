"""Console entry points of the nodes: a Ctrl-C during start-up ends quietly.

Importing a node module (rclpy, numpy, scipy, the numba cache) takes a second or more; a
SIGINT or SIGTERM in that time would print a KeyboardInterrupt traceback from deep inside an
import. The entry point installs its own handlers first, with nothing but the standard library
imported, and only then imports the node; :func:`mrfob_control.ros.runner.run_node` takes over
the signals once the node is built. It also sets the DDS transport the nodes use unless the
user chose one, and reclaims the shared memory that killed processes left
(:mod:`mrfob_control.ros.transport`).
"""

from __future__ import annotations

import importlib
import os
import signal
import sys

from mrfob_control.ros.transport import choose_transport, reclaim_dead_segments

__all__ = ['controller', 'launch', 'reference']


def _exit(signum, _frame) -> None:
    raise SystemExit(128 + signum)


def launch(module: str) -> None:
    """Import ``module`` with quiet SIGINT/SIGTERM handlers, then run its ``main()``.

    BLAS runs single-threaded in a node (set before numpy loads it, unless the user chose):
    the nodes' matrices are 4 to 7 states, and OpenBLAS's worker threads spin-wait, which
    under ``sched_priority`` (SCHED_FIFO) on one CPU starves the very thread they wait for
    (seen: a controller pinned with SCHED_FIFO hung in its passivity check).
    """
    for var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
        os.environ.setdefault(var, '1')
    choose_transport()  # before rclpy creates the participant (mrfob_control.ros.transport)
    reclaim_dead_segments()  # what killed processes left in /dev/shm (same module)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _exit)
    sys.exit(importlib.import_module(module).main())  # a node's main returns None: status 0


def controller() -> None:
    """``ros2 run mrfob_control controller``."""
    launch('mrfob_control.controller_node')


def reference() -> None:
    """``ros2 run mrfob_control reference``."""
    launch('mrfob_control.reference_node')
