"""The passivity guard as the running controller applies it: which sampled-loop risks count.

:func:`mrfob_control.core.passivity.guard` is the one rule (``analyze`` and the ``passivity``
command apply it too): with a joint's nominal J_m, k and its PD, an MR-FOB setting whose loop
is unstable at the controller's rate without delay is refused (docs/passivity.md, "Stability
of the sampled loop"). A running controller adds the risks of its timing, which only warn:
in real time one tick of delay (when the period is below the loop latency), the observer then
integrating the torque the actuator reports (interface mrfob) or its own command
(joint_state); and ticks ``gain_scale_interval`` apart, the longest hold run at full gains.
"""

from __future__ import annotations

import dataclasses

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.passivity import guard, GuardVerdict, LoopTiming, PDClosed

__all__ = ['LOOP_LATENCY', 'controller_verdict']

# [s] the in-band loop latency a period is compared with: a period at most this long really
# has a tick of delay, a longer one less (bench_realtime.py's latency column: a few tenths of
# a millisecond composed, more apart and under load).
LOOP_LATENCY = 1e-3


def controller_verdict(J_m: float, k: float, params: ControllerParams, *, period: float,
                       timing: str, interface: str,
                       gain_scale_interval: float) -> GuardVerdict | None:
    """Return the guard's verdict of one joint's setting as it will run (None: no MR-FOB)."""
    if params.compensation != 'mrfob':
        return None
    loop = LoopTiming(period, velocity=params.velocity,
                      omega_v=params.velocity_params.omega_v)
    risks = []
    if timing == 'realtime':
        if period <= LOOP_LATENCY:
            torque = 'applied' if interface == 'mrfob' else 'command'
            risks.append(('with one tick of delay',
                          dataclasses.replace(loop, delay=1, observer_torque=torque)))
        if gain_scale_interval > period:
            risks.append((f'when ticks come {gain_scale_interval * 1e3:g} ms apart (the gains '
                          'are scaled only beyond gain_scale_interval)',
                          dataclasses.replace(loop, period=gain_scale_interval)))
    return guard(J_m, k, params.J_r, params.f_r, params.omega_q, timing=loop, risks=risks,
                 pd=PDClosed(P=params.pd.P, D=params.pd.D, omega_d=params.pd.omega_d))
