"""Effort commands in the ros2_control profile, as the simulated plants take them.

A ``std_msgs/Float64MultiArray`` on the commands topic, one value per joint in ``joints``
order, read off the wire (:class:`mrfob_control.ros.cdr.Reader`: no message object per
command). As a ForwardCommandController does, a command of the wrong length or with a
non-finite value is dropped, with a throttled warning naming why; in lockstep the step index
k travels in a ``layout.dim`` entry labelled ``lockstep_step``
(:mod:`mrfob_control.interfaces`). Shared by the actuator node and the arm node.
"""

from __future__ import annotations

import math

from mrfob_control.interfaces import LOCKSTEP_STEP
from mrfob_control.ros.cdr import Reader
from std_msgs.msg import Float64MultiArray

__all__ = ['command_reader', 'read_effort_command']


def command_reader() -> Reader:
    """Return the reader of a command's ``layout.dim`` and ``data``."""
    return Reader(Float64MultiArray, ('layout.dim', 'data'))


def read_effort_command(reader: Reader, data: bytes, joints, logger
                        ) -> tuple[int | None, tuple | None]:
    """Return (lockstep step index or None, the values) of a command; (None, None): dropped."""
    try:
        dims, values = reader(data)
    except ValueError as exc:
        logger.warn(f'command is not a Float64MultiArray ({exc}); dropped',
                    throttle_duration_sec=1.0)
        return None, None
    if len(values) != len(joints):
        logger.warn(f'command with {len(values)} values for {len(joints)} joints '
                    f'{list(joints)}; dropped', throttle_duration_sec=1.0)
        return None, None
    if not all(math.isfinite(v) for v in values):
        logger.warn(f'command {list(values)} is not finite; dropped', throttle_duration_sec=1.0)
        return None, None
    return next((d.size for d in dims if d.label == LOCKSTEP_STEP), None), values
