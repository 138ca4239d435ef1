"""Model Reference Friction Observer (MR-FOB, paper eq. 2) and a conventional DOB baseline.

Continuous law, Q(s) = omega_q / (s + omega_q), omega_q in rad/s (the paper quotes Hz:
100 Hz means omega_q = 2 pi 100 rad/s):

    tau_m       = u + tau_frc_hat
    tau_frc_hat = Q(s) [ (tau_m - tau_e) - (J_r s + f_r) theta_dot ]

realised without differentiating theta_dot through Q(s) s = omega_q (1 - Q(s)):

    tau_frc_hat = z - J_r omega_q theta_dot,
    z = Q(s) [ (tau_m - tau_e) + (J_r omega_q - f_r) theta_dot ].

Discrete form at the controller period T (exact ZOH discretisation of Q, a = exp(-omega_q T)):

    tau_frc_hat[k] = z[k] - J_r omega_q theta_dot[k]
    tau_m[k]       = sat(u[k] + tau_frc_hat[k])
    z[k+1]         = a z[k] + (1 - a) [ (tau_m[k] - tau_e[k]) + (J_r omega_q - f_r) theta_dot[k] ]

with the applied (clamped) tau_m in the update (anti-windup) and z[0] = 0. A parameter change
(J_r, f_r, omega_q -> new) is bumpless: z <- z + (J_r' omega_q' - J_r omega_q) theta_dot[k-1]
keeps the output unchanged for the last velocity seen; a follows the new omega_q.

The DOB baseline (nominal inertia J_n, input tau_m only) is the same filter with tau_e := 0,
f_r := 0, J_r := J_n:  d_hat = Q(s) [tau_m - J_n s theta_dot].
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

from numba import njit
import numpy as np

from mrfob_control.core.limits import saturate
from mrfob_control.core.table_i import reference_inertia, TABLE_I
from mrfob_control.core.validation import quantity, validate_fields

__all__ = [
    'DOB',
    'MRFOB',
    'DOBParams',
    'MRFOBParams',
    'N_OBSERVER_STATE',
    'observer_commit',
    'observer_output',
    'observer_retune',
]

# State layout at offset i0: [z, theta_dot of the last update].
N_OBSERVER_STATE = 2


@njit(cache=True)
def observer_output(st, i0, J_r, omega_q, theta_dot):
    """Return tau_frc_hat[k] = z[k] - J_r omega_q theta_dot[k] [N m]."""
    return st[i0] - J_r * omega_q * theta_dot


@njit(cache=True)
def observer_commit(st, i0, J_r, f_r, omega_q, tau_m, tau_e, theta_dot, dt):
    """Advance z with the applied tau_m[k] [N m], tau_e[k] [N m], theta_dot[k] over dt [s]."""
    a = math.exp(-omega_q * dt)
    st[i0] = a * st[i0] + (1.0 - a) * ((tau_m - tau_e) + (J_r * omega_q - f_r) * theta_dot)
    st[i0 + 1] = theta_dot


@njit(cache=True)
def observer_retune(st, i0, J_r, omega_q, J_r_new, omega_q_new):
    """Bumpless change: z += (J_r' omega_q' - J_r omega_q) theta_dot[k-1]."""
    st[i0] += (J_r_new * omega_q_new - J_r * omega_q) * st[i0 + 1]


@dataclass(frozen=True)
class MRFOBParams:
    """MR-FOB reference model and filter; defaults: J_r = 1.1 J_m, f_r = 0, 20 Hz."""

    J_r: float = quantity(reference_inertia(), 'kg m^2', 'reference inertia J_r', gt=0.0)
    f_r: float = quantity(0.0, 'N m s/rad', 'reference viscous friction f_r', ge=0.0)
    omega_q: float = quantity(TABLE_I['validation']['omega_q'], 'rad/s',
                              'Q(s) cut-off omega_q (not Hz)', gt=0.0)

    def __post_init__(self) -> None:
        """Validate: J_r > 0, f_r >= 0, omega_q > 0, all finite."""
        validate_fields(self)


@dataclass(frozen=True)
class DOBParams:
    """Conventional DOB: nominal inertia J_n and filter cut-off omega_q [rad/s]."""

    J_n: float = quantity(TABLE_I['validation']['J_m'], 'kg m^2', 'nominal inertia J_n',
                          gt=0.0)
    omega_q: float = quantity(TABLE_I['validation']['omega_q'], 'rad/s',
                              'Q(s) cut-off omega_q (not Hz)', gt=0.0)

    def __post_init__(self) -> None:
        """Validate: J_n > 0, omega_q > 0, finite."""
        validate_fields(self)


class MRFOB:
    """One-step MR-FOB: ``update(u, tau_e, theta_dot, dt) -> tau_m`` [N m].

    After an update, :attr:`tau_frc_hat` [N m] is the estimate used in that step.
    """

    def __init__(self, params: MRFOBParams | None = None) -> None:
        """Build the observer with z[0] = 0."""
        self.params = MRFOBParams() if params is None else params
        self._st = np.zeros(N_OBSERVER_STATE)
        self.tau_frc_hat = 0.0

    def reset(self) -> None:
        """Return to z = 0."""
        self._st[:] = 0.0
        self.tau_frc_hat = 0.0

    def set_params(self, params: MRFOBParams | None = None, **changes: float) -> None:
        """Change J_r, f_r, omega_q bumplessly; validated before use."""
        new = replace(self.params if params is None else params, **changes)
        observer_retune(self._st, 0, self.params.J_r, self.params.omega_q, new.J_r, new.omega_q)
        self.params = new

    def update(self, u: float, tau_e: float, theta_dot: float, dt: float,
               tau_max: float = math.inf) -> float:
        """Return tau_m = sat(u + tau_frc_hat) [N m] and advance the filter by dt [s].

        u, tau_e [N m]; theta_dot [rad/s]; tau_max [N m] is the clamp of tau_m (inf: none).
        """
        p = self.params
        hat = observer_output(self._st, 0, p.J_r, p.omega_q, float(theta_dot))
        tau_m = saturate(float(u) + hat, float(tau_max))
        observer_commit(self._st, 0, p.J_r, p.f_r, p.omega_q, tau_m, float(tau_e),
                        float(theta_dot), float(dt))
        self.tau_frc_hat = hat
        return tau_m


class DOB:
    """One-step conventional DOB: ``update(u, theta_dot, dt) -> tau_m`` [N m]."""

    def __init__(self, params: DOBParams | None = None) -> None:
        """Build the observer with zero state."""
        self.params = DOBParams() if params is None else params
        self._st = np.zeros(N_OBSERVER_STATE)
        self.tau_frc_hat = 0.0  # disturbance estimate d_hat [N m] (friction + environment)

    def reset(self) -> None:
        """Return to zero state."""
        self._st[:] = 0.0
        self.tau_frc_hat = 0.0

    def set_params(self, params: DOBParams | None = None, **changes: float) -> None:
        """Change J_n, omega_q bumplessly; validated before use."""
        new = replace(self.params if params is None else params, **changes)
        observer_retune(self._st, 0, self.params.J_n, self.params.omega_q, new.J_n, new.omega_q)
        self.params = new

    def update(self, u: float, theta_dot: float, dt: float, tau_max: float = math.inf) -> float:
        """Return tau_m = sat(u + d_hat) [N m] and advance the filter by dt [s]."""
        p = self.params
        hat = observer_output(self._st, 0, p.J_n, p.omega_q, float(theta_dot))
        tau_m = saturate(float(u) + hat, float(tau_max))
        observer_commit(self._st, 0, p.J_n, 0.0, p.omega_q, tau_m, 0.0, float(theta_dot),
                        float(dt))
        self.tau_frc_hat = hat
        return tau_m
