"""The controller's own state output: one ``ControllerState`` per joint and tick.

Topic ``controller_state`` for one joint, ``<joint>/controller_state`` for several (relative:
under the node's namespace). What the recorder, ``analyze`` and a user's plots read.
"""

from __future__ import annotations

import math

from mrfob_control.core.compensation import I_TAU_E, I_VALID
from mrfob_control.ros.timing import set_stamp
from mrfob_control.ros.wire import create_fast_publisher, destroy_publisher
from mrfob_interfaces.msg import ControllerState

__all__ = ['ControllerOutputs']


class ControllerOutputs:
    """Per-joint ControllerState publishers, filled from the core after a tick."""

    def __init__(self, node, joints, qos) -> None:
        topics = (['controller_state'] if len(joints) == 1 else
                  [f'{j}/controller_state' for j in joints])
        self._pubs = [create_fast_publisher(node, ControllerState, t, qos) for t in topics]
        self._msgs = [ControllerState() for _ in joints]
        self._saturated = 0

    def fill(self, node, tau_ref, x, faults, stamp_ns: int, no_state: bool,
             lost: bool) -> list[ControllerState]:
        """Describe the tick just computed (``x``: the core's inputs, ``faults`` per joint).

        ``no_state``: no state ever arrived (tau_e unknown: NaN). The messages are this
        object's own, refilled every tick (publish() serializes at once).
        """
        core = node.core
        outs = self._msgs
        u, hat, tau_m, v = core.u, core.tau_frc_hat, core.tau_m, core.theta_dot
        for i, out in enumerate(outs):
            params = core.params[i]
            used = x[i, I_VALID] != 0.0
            set_stamp(out.header.stamp, stamp_ns)
            out.environment_lost = lost
            out.stale_input = not used and not lost
            out.fault = faults[i]
            out.tau_e = math.nan if no_state else float(x[i, I_TAU_E])
            if used:
                out.u, out.tau_frc_hat, out.theta_dot = float(u[i]), float(hat[i]), float(v[i])
                out.saturated = abs(out.u + out.tau_frc_hat) > params.tau_max
                self._saturated += out.saturated
            else:
                out.u = out.tau_frc_hat = out.theta_dot = 0.0
                out.saturated = False
            out.tau_ref = float(tau_ref[i])
            out.tau_err = out.tau_ref - out.tau_e
            out.tau_m = float(tau_m[i])
            out.mode = params.compensation
            out.j_r, out.f_r, out.omega_q = params.J_r, params.f_r, params.omega_q
            out.tick = node.tick
        return outs

    def publish(self, outs) -> None:
        """Publish one ControllerState per joint."""
        for pub, out in zip(self._pubs, outs, strict=True):
            pub.publish(out)

    def take_saturated(self) -> int:
        """Return the saturated ticks counted since the last call."""
        n, self._saturated = self._saturated, 0
        return n

    def destroy(self, node) -> None:
        """Destroy the publishers."""
        for pub in self._pubs:
            destroy_publisher(node, pub)
        self._pubs = []
