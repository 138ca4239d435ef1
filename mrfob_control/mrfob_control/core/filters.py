"""Filtered backward-difference derivative shared by the PD derivative and velocity estimator.

For a sampled signal x[k] at period T [s] and cut-off omega [rad/s]:

    d[k] = a d[k-1] + (1 - a) (x[k] - x[k-1]) / T,     a = exp(-omega T)

i.e. the backward difference followed by the exact zero-order-hold discretisation of the
first-order low-pass omega / (s + omega) (the same discretisation as the MR-FOB's Q(s)). It is
exact in steady state for a ramp (no bias) and its frequency-response gain is bounded at all
frequencies, the largest being 2 (1 - a) / (T (1 + a)) <= omega at the Nyquist frequency, so
sensor noise is not amplified without bound (the raw difference has gain 2/T there).
``omega = inf`` gives the raw backward difference.

On the first call d = 0 (the signal is taken as constant before it was first seen), so a
non-zero initial value does not kick the derivative.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ['N_FILTER_STATE', 'lowpass_difference_step']

# State layout at offset i0: [x_prev, d, initialised (0/1)].
N_FILTER_STATE = 3


@njit(cache=True)
def lowpass_difference_step(st, i0, x, omega, dt):
    """Update the filter state ``st[i0:i0+3]`` with sample x at period dt [s]; return d[k]."""
    if st[i0 + 2] == 0.0:
        st[i0] = x
        st[i0 + 1] = 0.0
        st[i0 + 2] = 1.0
        return 0.0
    a = math.exp(-omega * dt) if math.isfinite(omega) else 0.0
    d = a * st[i0 + 1] + (1.0 - a) * (x - st[i0]) / dt
    st[i0] = x
    st[i0 + 1] = d
    return d
