"""The controller's own state output, one message per tick: what the recorder and plots read.

- ``mrfob`` profile (one joint): ``mrfob_interfaces/ControllerState`` on ``controller_state``.
- ``joint_state`` profile (N joints): one ``ControllerStateArray`` on ``controller_state``
  with every joint's fields as arrays (one message per tick whatever the number of joints).

Relative topics: under the node's namespace. The bytes are packed from the core's arrays
(no message object per tick: :mod:`mrfob_control.ros.wire`, :mod:`mrfob_control.ros.cdr`);
the last tick's are kept, so that lockstep can answer a re-sent state with them again.
"""

from __future__ import annotations

import math

import numpy as np

from mrfob_control.core.compensation import I_TAU_E, I_VALID
from mrfob_control.ros.cdr import Frame
from mrfob_control.ros.wire import codec_for
from mrfob_interfaces.msg import ControllerState, ControllerStateArray

__all__ = ['ControllerOutputs']

_STATE = codec_for(ControllerState)
_ARRAYS = ('tau_ref', 'tau_e', 'tau_err', 'u', 'tau_frc_hat', 'tau_m', 'theta_dot', 'j_r',
           'f_r', 'omega_q', 'stale_input', 'saturated', 'environment_lost')


class ControllerOutputs:
    """The controller_state publisher, filled from the core after a tick."""

    def __init__(self, node, joints, qos, interface: str) -> None:
        self._array = interface == 'joint_state'
        msg_type = ControllerStateArray if self._array else ControllerState
        self._pub = node.create_publisher(msg_type, 'controller_state', qos)
        self._saturated = 0
        self.data = b''  # the last tick's message
        n = len(joints)
        if self._array:
            self._frame = Frame(ControllerStateArray, {
                'joint_names': list(joints), 'mode': [''] * n, 'fault': [''] * n,
                **dict.fromkeys(_ARRAYS, n)})
        self._lost = False

    def fill(self, core, tau_ref, x, faults, stamp_ns: int, no_state: bool, lost: bool,
             tick: int) -> bytes:
        """Describe the tick just computed (``x``: the core's inputs, ``faults`` per joint).

        ``no_state``: no state ever arrived (tau_e unknown: NaN). Returns the bytes.
        """
        params = core.params
        self._lost = lost
        sec, nanosec = stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000
        if not self._array:  # one joint: plain floats (numpy on one element costs more)
            c = params[0]
            row = x[0]
            ok = row[I_VALID] != 0.0
            ref = float(tau_ref[0])
            te = math.nan if no_state else float(row[I_TAU_E])
            u = float(core.u[0]) if ok else 0.0
            hat = float(core.tau_frc_hat[0]) if ok else 0.0
            saturated = ok and abs(u + hat) > c.tau_max
            self._saturated += saturated
            self._values = [sec, nanosec, '', ref, te, ref - te, u, hat, float(core.tau_m[0]),
                            float(core.theta_dot[0]) if ok else 0.0, c.compensation, c.J_r,
                            c.f_r, c.omega_q, not ok and not lost, saturated, tick, lost,
                            faults[0]]
            self.data = _STATE.pack(self._values)
            return self.data
        used = x[:, I_VALID] != 0.0
        tau_e = np.full(len(params), math.nan) if no_state else x[:, I_TAU_E]
        u = np.where(used, core.u, 0.0)
        hat = np.where(used, core.tau_frc_hat, 0.0)
        saturated = used & (np.abs(u + hat) > [p.tau_max for p in params])
        self._saturated += int(np.count_nonzero(saturated))
        f = self._frame
        modes = [p.compensation for p in params]
        if f.value('mode') != modes:
            f.set('mode', modes)
        if f.value('fault') != faults:
            f.set('fault', list(faults))
        f['header.stamp.sec'][...] = sec
        f['header.stamp.nanosec'][...] = nanosec
        f['tau_ref'][:] = tau_ref
        f['tau_e'][:] = tau_e
        f['tau_err'][:] = f['tau_ref'] - f['tau_e']
        f['u'][:] = u
        f['tau_frc_hat'][:] = hat
        f['tau_m'][:] = core.tau_m
        f['theta_dot'][:] = np.where(used, core.theta_dot, 0.0)
        f['j_r'][:] = [p.J_r for p in params]
        f['f_r'][:] = [p.f_r for p in params]
        f['omega_q'][:] = [p.omega_q for p in params]
        f['stale_input'][:] = ~used & (not lost)
        f['saturated'][:] = saturated
        f['environment_lost'][:] = lost
        f['tick'][...] = tick
        self.data = f.data()
        return self.data

    def publish(self) -> None:
        """Publish the last tick's state."""
        self._pub.publish(self.data)

    def flag_environment_lost(self) -> bool:
        """Set environment_lost in the last tick's state and publish it; False if it was set.

        Lockstep: the actuator waits for a lost environment and re-sends its state; the
        controller says so once (same stamp and values, the flag set).
        """
        if self._lost:
            return False
        self._lost = True
        if self._array:
            self._frame['environment_lost'][:] = True
            self.data = self._frame.data()
        else:
            self._values[-2] = True
            self.data = _STATE.pack(self._values)
        self.publish()
        return True

    def take_saturated(self) -> int:
        """Return the saturated ticks counted since the last call."""
        n, self._saturated = self._saturated, 0
        return n

    def destroy(self, node) -> None:
        """Destroy the publisher."""
        node.destroy_publisher(self._pub)
