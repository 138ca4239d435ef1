"""PD force controller with tau_ref feed-forward (paper Sections III-IV, P = 5, D = 0.1).

    tau_err = tau_ref - tau_e
    u       = tau_ref + P tau_err + D d_f(tau_err)

d_f is the filtered derivative of :mod:`filters`: backward difference of tau_err followed by a
first-order low-pass with cut-off omega_d [rad/s] (default 2 pi 100 rad/s, i.e. 100 Hz, well
above the paper's ~15 Hz force bandwidth), discretised with the exact ZOH pole
a = exp(-omega_d T) at the controller period T. The derivative's frequency-response gain is
at most D omega_d (at the Nyquist frequency), so noise is not amplified without bound.
The first sample gives d_f = 0 (no derivative kick at start-up).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

from numba import njit
import numpy as np

from mrfob_control.core.filters import N_FILTER_STATE, lowpass_difference_step
from mrfob_control.core.table_i import TABLE_I
from mrfob_control.core.validation import quantity, validate_fields

__all__ = ['DEFAULT_OMEGA_D', 'PDController', 'PDParams', 'pd_step']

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


@njit(cache=True)
def pd_step(st, i0, P, D, omega_d, tau_ref, tau_e, dt):
    """Return u = tau_ref + P e + D d_f(e) [N m], e = tau_ref - tau_e; updates st[i0:i0+3]."""
    e = tau_ref - tau_e
    d = lowpass_difference_step(st, i0, e, omega_d, dt)
    return tau_ref + P * e + D * d


class PDController:
    """One-step PD force controller: ``update(tau_ref, tau_e, dt) -> u`` [N m]."""

    def __init__(self, params: PDParams | None = None) -> None:
        """Build the controller with ``params`` (defaults: Table I)."""
        self.params = PDParams() if params is None else params
        self._st = np.zeros(N_FILTER_STATE)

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
                       float(dt))
