"""PD force controller with tau_ref feed-forward (paper Sections III-IV, P = 5, D = 0.1).

    tau_err = tau_ref - tau_e
    u       = tau_ref + P tau_err + D d_f(tau_err)

d_f is the filtered derivative of :mod:`filters`: backward difference of tau_err followed by a
first-order low-pass with cut-off omega_d [rad/s] (default 2 pi 100 rad/s, i.e. 100 Hz, well
above the paper's ~15 Hz force bandwidth), discretised with the exact ZOH pole
a = exp(-omega_d T) at the controller period T. The derivative's frequency-response gain is
at most D omega_d (at the Nyquist frequency), so noise is not amplified without bound.
The first sample gives d_f = 0 (no derivative kick at start-up).

In real time the reference and the measurement have their own clocks: tau_ref is differenced
over dt, the time since the last tick, and tau_e over dt_sample, the time between the
measurements of this tick and of the last, d(tau_err)/dt ~ delta tau_ref / dt -
delta tau_e / dt_sample. Differencing both over dt read the change of a state that arrived
late (a starved loop: states 15 ms apart, ticks 0.3 ms apart) as a rate 50 times too high:
D d_f reached -92 N m in a real-time run beside two CPU hogs (Dec 21) and drove the stiff
segment unstable. With dt_sample = dt (a fixed period: lockstep, offline) the difference is
the textbook one, to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

from numba import njit
import numpy as np

from mrfob_control.core.table_i import TABLE_I
from mrfob_control.core.validation import quantity, validate_fields

__all__ = ['DEFAULT_OMEGA_D', 'N_PD_STATE', 'PDController', 'PDParams', 'pd_step']

DEFAULT_OMEGA_D = 2.0 * math.pi * 100.0  # derivative filter cut-off [rad/s] (100 Hz)


@dataclass(frozen=True)
class PDParams:
    """Gains of the PD force controller."""

    P: float = quantity(TABLE_I['validation']['P'], '-', 'PD proportional gain P (Table I)',
                        ge=0.0)
    D: float = quantity(TABLE_I['validation']['D'], 's', 'PD derivative gain D (Table I)',
                        ge=0.0)
    omega_d: float = quantity(DEFAULT_OMEGA_D, 'rad/s', 'PD derivative filter cut-off '
                              'omega_d (inf: unfiltered)', gt=0.0, allow_inf=True)

    def __post_init__(self) -> None:
        """Validate: P, D finite >= 0; omega_d > 0 (inf allowed)."""
        validate_fields(self)


# PD filter state at offset i0: [tau_ref, tau_e of the last sample, d_f, initialised (0/1)].
N_PD_STATE = 4


@njit(cache=True)
def pd_step(st, i0, P, D, omega_d, tau_ref, tau_e, dt, dt_sample):
    """Return u = tau_ref + P e + D d_f(e) [N m], e = tau_ref - tau_e; updates st[i0:i0+4].

    d_f is the filtered difference of :mod:`filters` with tau_ref differenced over dt [s] and
    tau_e over dt_sample [s] (module docstring).
    """
    e = tau_ref - tau_e
    if st[i0 + 3] == 0.0:
        d = 0.0
        st[i0 + 3] = 1.0
    else:
        a = math.exp(-omega_d * dt) if math.isfinite(omega_d) else 0.0
        if dt_sample == dt:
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
    """One-step PD force controller: ``update(tau_ref, tau_e, dt) -> u`` [N m]."""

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
        return pd_step(self._st, 0, p.P, p.D, p.omega_d, float(tau_ref), float(tau_e),
                       float(dt), float(dt))
