"""PD force controller with tau_ref feed-forward (paper Sections III-IV, P = 5, D = 0.1).

    tau_err = tau_ref - tau_e
    u       = tau_ref + P tau_err + D d_f(tau_err)     derivative_on = 'error' (default)
    u       = tau_ref + P tau_err - D d_f(tau_e)       derivative_on = 'measurement'

The paper gives "a simple PD" without saying which. On the error, every step of tau_ref kicks
the derivative (D (1 - a) delta(tau_ref) / T on the step's tick: 21.6 N m for the 0.4 N m steps of
Fig. 7 at 2 kHz); on the measurement there is no kick, the closed loop has the same poles and loses
the zero the derivative puts on the reference path (docs/derivative.md compares both on
Fig. 7). They are the same law when tau_ref is constant, and for the passivity analysis
(tau_ref = 0).

d_f is the filtered derivative of :mod:`filters`: backward difference followed by a
first-order low-pass with cut-off omega_d [rad/s] (default 2 pi 100 rad/s, i.e. 100 Hz, well
above the paper's ~15 Hz force bandwidth), discretised with the exact ZOH pole
a = exp(-omega_d T) at the controller period T. The derivative's frequency-response gain is
at most D omega_d (at the Nyquist frequency), so noise is not amplified without bound.
The first sample gives d_f = 0 (no derivative kick at start-up).

Switching derivative_on while running keeps the filter state d as it is. d_f is linear, so
d_f(tau_err) = d_f(tau_ref) - d_f(tau_e): the two forms differ only in whether the increments
of tau_ref enter d, from the switch on. Hence a switch changes nothing on the tick it takes
effect unless tau_ref moves on that very tick; a reference kick in flight when switching to
'measurement' decays at the filter pole as it would have; switching to 'error' while tau_ref
ramps at a rate r brings D r in over the filter's time constant 1/omega_d, (1 - a) of it per
tick. Resetting d to the other form's value instead would drop (or add) D d_f(tau_ref) in one
tick: up to the whole kick, 21.6 N m right after a Fig. 7 step.

In real time the reference and the measurement have their own clocks: tau_ref is differenced
over dt, the time since the last tick, and tau_e over dt_sample, the time between the
measurements of this tick and of the last, d(tau_err)/dt ~ delta tau_ref / dt -
delta tau_e / dt_sample. Differencing both over dt read the change of a state that arrived
late (a starved loop: states 15 ms apart, ticks 0.3 ms apart) as a rate 50 times too high:
D d_f reached -92 N m in a real-time run beside two CPU hogs and drove the stiff segment
unstable (docs/realtime.md, "A starved controller"). With dt_sample = dt (a fixed period:
lockstep, offline) the difference is the textbook one, to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

from numba import njit
import numpy as np

from mrfob_control.core.table_i import TABLE_I
from mrfob_control.core.validation import choice, quantity, validate_fields

__all__ = ['DEFAULT_OMEGA_D', 'DERIVATIVE_ON', 'N_PD_STATE', 'PDController', 'PDParams',
           'pd_step']

DEFAULT_OMEGA_D = 2.0 * math.pi * 100.0  # derivative filter cut-off [rad/s] (100 Hz)
DERIVATIVE_ON = ('error', 'measurement')  # what D differentiates (module docstring)


@dataclass(frozen=True)
class PDParams:
    """Gains of the PD force controller."""

    P: float = quantity(TABLE_I['validation']['P'], '-', 'PD proportional gain P (Table I)',
                        ge=0.0)
    D: float = quantity(TABLE_I['validation']['D'], 's', 'PD derivative gain D (Table I)',
                        ge=0.0)
    omega_d: float = quantity(DEFAULT_OMEGA_D, 'rad/s', 'PD derivative filter cut-off '
                              'omega_d (inf: unfiltered)', gt=0.0, allow_inf=True)
    derivative_on: str = choice('error', DERIVATIVE_ON, 'what the PD derivative acts on: '
                                'error = tau_ref - tau_e (kicks at reference steps), '
                                'measurement = -tau_e (no kick); a live switch is bumpless')

    def __post_init__(self) -> None:
        """Validate: P, D finite >= 0; omega_d > 0 (inf allowed); derivative_on a choice."""
        validate_fields(self)


# PD filter state at offset i0: [tau_ref, tau_e of the last sample, d_f, initialised (0/1)].
N_PD_STATE = 4


@njit(cache=True)
def pd_step(st, i0, P, D, omega_d, on_measurement, tau_ref, tau_e, dt, dt_sample):
    """Return u [N m] (module docstring); updates st[i0:i0+4].

    u = tau_ref + P e + D d_f(e), e = tau_ref - tau_e, or with ``on_measurement``
    u = tau_ref + P e - D d_f(tau_e). d_f is the filtered difference of :mod:`filters` with
    tau_ref differenced over dt [s] and tau_e over dt_sample [s]; the state d is shared by
    both forms, so that switching ``on_measurement`` between calls is bumpless.
    """
    e = tau_ref - tau_e
    if st[i0 + 3] == 0.0:
        d = 0.0
        st[i0 + 3] = 1.0
    else:
        a = math.exp(-omega_d * dt) if math.isfinite(omega_d) else 0.0
        if on_measurement:
            # d is d_f(-tau_e) here: the reference does not enter it.
            d = a * st[i0 + 2] + (1.0 - a) * (st[i0 + 1] - tau_e) / dt_sample
        elif dt_sample == dt:
            # filters.lowpass_difference_step on e, in its order of operations: to the bit.
            d = a * st[i0 + 2] + (1.0 - a) * (e - (st[i0] - st[i0 + 1])) / dt
        else:
            d = a * st[i0 + 2] + (1.0 - a) * ((tau_ref - st[i0]) / dt
                                              - (tau_e - st[i0 + 1]) / dt_sample)
    st[i0] = tau_ref
    st[i0 + 1] = tau_e
    st[i0 + 2] = d
    return tau_ref + P * e + D * d


class PDController:
    """One-step PD force controller: ``update(tau_ref, tau_e, dt) -> u`` [N m].

    :meth:`set_params` keeps the derivative filter's state, so a change of ``derivative_on``
    (or of the gains) is bumpless (module docstring).
    """

    def __init__(self, params: PDParams | None = None) -> None:
        """Build the controller with ``params`` (defaults: Table I)."""
        self.params = PDParams() if params is None else params
        self._st = np.zeros(N_PD_STATE)

    def reset(self) -> None:
        """Forget the derivative filter state."""
        self._st[:] = 0.0

    def set_params(self, params: PDParams | None = None, **changes: float) -> None:
        """Replace the gains (a PDParams or field=value changes); validated before use."""
        self.params = replace(self.params if params is None else params, **changes)

    def update(self, tau_ref: float, tau_e: float, dt: float) -> float:
        """Return u [N m] for tau_ref, tau_e [N m] at period dt [s]."""
        p = self.params
        return pd_step(self._st, 0, p.P, p.D, p.omega_d, p.derivative_on == 'measurement',
                       float(tau_ref), float(tau_e), float(dt), float(dt))
