"""Model Reference Friction Observer (MR-FOB, paper eq. 2) and a conventional DOB baseline.

Continuous law, Q(s) = omega_q / (s + omega_q), omega_q in rad/s (the paper quotes Hz:
100 Hz means omega_q = 2 pi 100 rad/s):

    tau_m       = u + tau_frc_hat
    tau_frc_hat = Q(s) [ (tau_m - tau_e) - (J_r s + f_r) theta_dot ]

realised without differentiating theta_dot through Q(s) s = omega_q (1 - Q(s)):

    tau_frc_hat = z - J_r omega_q theta_dot,
    z = Q(s) [ (tau_m - tau_e) + (J_r omega_q - f_r) theta_dot ].

Discrete form (exact ZOH discretisation of Q): at tick k, dt_k [s] after tick k-1,

    z[k]           = a_k z[k-1] + (1 - a_k) [ (tau_m[k-1] - tau_e[k-1])
                                               + (J_r omega_q - f_r) theta_dot[k-1] ],
                     a_k = exp(-omega_q dt_k)
    tau_frc_hat[k] = z[k] - J_r omega_q theta_dot[k]
    tau_m[k]       = sat(u[k] + tau_frc_hat[k])

with the applied (clamped) tau_m in the update (anti-windup) and z[0] = 0. The update of z
over [t_(k-1), t_k] is completed at tick k (:func:`observer_advance`), when the time that
really elapsed is known: at a fixed period dt_k = T it is the textbook recursion, and a tick
that came late (a missed timer period) integrates the longer interval instead of treating it
as one period. The torque that entered the plant over that interval can replace the command
there (``tau_applied``: the actuator clamped it, timed out or lost its environment), so what
did not happen is not read as friction. :func:`observer_hold` drops the pending update (the
loop did not run: stale input). A parameter change (J_r, f_r, omega_q -> new) is bumpless:
z <- z + (J_r' omega_q' - J_r omega_q) theta_dot[k-1] keeps the output unchanged for the last
velocity seen; a follows the new omega_q from the next interval on.

A hold is bumpless too: the first output after it keeps the last estimate,
z <- z + J_r omega_q (theta_dot[k] - theta_dot[last update]). Without that, the velocity
change over the gap (the plant ran on while no input arrived) appears in tau_frc_hat as
J_r omega_q delta(theta_dot) in one step, many times the true friction, and decays only with
omega_q. ``test_a_hold_resumes_without_a_jump_of_the_estimate`` (tests/control/
test_elapsed_time.py) runs 50 ms holds with and without the bumpless resume: > 5 N m against
<= 2 N m, the true friction below 1 N m.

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
    'observer_advance',
    'observer_commit',
    'observer_hold',
    'observer_output',
    'observer_reset_to',
    'observer_retune',
    'observer_step',
]

# State layout at offset i0: z, theta_dot of the last update, whether an update of z is
# pending, and its terms: tau_m[k-1], tau_e[k-1], (J_r omega_q - f_r) theta_dot[k-1],
# omega_q in force at k-1, the bumpless offset of retunes since k-1, and whether the last
# tick was a hold (the next output resumes bumplessly).
N_OBSERVER_STATE = 9
_Z, _V, _PENDING, _TAU, _TAU_E, _C, _OMEGA_Q, _OFFSET, _HELD = range(N_OBSERVER_STATE)


@njit(cache=True)
def observer_output(st, i0, J_r, omega_q, theta_dot):
    """Return tau_frc_hat[k] = z[k] - J_r omega_q theta_dot[k] [N m] (after the advance).

    The first output after a hold equals the last one before it (module docstring).
    """
    if st[i0 + _HELD] != 0.0:
        st[i0 + _Z] += J_r * omega_q * (theta_dot - st[i0 + _V])
        st[i0 + _HELD] = 0.0
    return st[i0 + _Z] - J_r * omega_q * theta_dot


@njit(cache=True)
def observer_advance(st, i0, dt, tau_applied, use_applied):
    """Complete the pending update of z over the elapsed dt [s] since the last tick.

    ``use_applied``: the torque that entered the plant, ``tau_applied`` [N m], replaces the
    command of the last tick (a clamp, timeout or lost environment at the actuator).
    """
    if st[i0 + _PENDING] == 0.0:
        return
    tau = tau_applied if use_applied else st[i0 + _TAU]
    a = math.exp(-st[i0 + _OMEGA_Q] * dt)
    st[i0 + _Z] = a * st[i0 + _Z] + (1.0 - a) * ((tau - st[i0 + _TAU_E]) + st[i0 + _C])
    if st[i0 + _OFFSET] != 0.0:
        st[i0 + _Z] += st[i0 + _OFFSET]
    st[i0 + _PENDING] = 0.0
    st[i0 + _OFFSET] = 0.0


@njit(cache=True)
def observer_commit(st, i0, J_r, f_r, omega_q, tau_m, tau_e, theta_dot):
    """Record tick k's applied tau_m [N m], tau_e [N m], theta_dot [rad/s] for the next advance."""
    st[i0 + _V] = theta_dot
    st[i0 + _PENDING] = 1.0
    st[i0 + _TAU] = tau_m
    st[i0 + _TAU_E] = tau_e
    st[i0 + _C] = (J_r * omega_q - f_r) * theta_dot
    st[i0 + _OMEGA_Q] = omega_q
    st[i0 + _OFFSET] = 0.0


@njit(cache=True)
def observer_hold(st, i0):
    """Drop the pending update: the estimate stays as it is until the next tick that runs."""
    if st[i0 + _OFFSET] != 0.0:
        st[i0 + _Z] += st[i0 + _OFFSET]
    st[i0 + _PENDING] = 0.0
    st[i0 + _OFFSET] = 0.0
    st[i0 + _HELD] = 1.0


@njit(cache=True)
def observer_retune(st, i0, J_r, omega_q, J_r_new, omega_q_new):
    """Bumpless change: z += (J_r' omega_q' - J_r omega_q) theta_dot[k-1]."""
    delta = (J_r_new * omega_q_new - J_r * omega_q) * st[i0 + _V]
    if st[i0 + _PENDING] != 0.0:
        st[i0 + _OFFSET] += delta  # added to z[k] when the pending update completes
    else:
        st[i0 + _Z] += delta


@njit(cache=True)
def observer_reset_to(st, i0, z):
    """Start an observer switched in at z (nothing pending)."""
    st[i0 + _Z] = z
    st[i0 + _PENDING] = 0.0
    st[i0 + _OFFSET] = 0.0
    st[i0 + _HELD] = 0.0


def observer_step(st, J_r, f_r, omega_q, u, tau_e, theta_dot, dt, tau_max):
    """Run one tick of the observer alone (advance, output, clamp, commit): (tau_m, hat)."""
    observer_advance(st, 0, dt, 0.0, False)
    hat = observer_output(st, 0, J_r, omega_q, theta_dot)
    tau_m = saturate(u + hat, tau_max)
    observer_commit(st, 0, J_r, f_r, omega_q, tau_m, tau_e, theta_dot)
    return tau_m, hat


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
        """Return tau_m = sat(u + tau_frc_hat) [N m]; dt [s] is the time since the last update.

        u, tau_e [N m]; theta_dot [rad/s]; tau_max [N m] is the clamp of tau_m (inf: none).
        """
        p = self.params
        tau_m, self.tau_frc_hat = observer_step(self._st, p.J_r, p.f_r, p.omega_q, float(u),
                                                float(tau_e), float(theta_dot), float(dt),
                                                float(tau_max))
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
        """Return tau_m = sat(u + d_hat) [N m]; dt [s] is the time since the last update."""
        p = self.params
        tau_m, self.tau_frc_hat = observer_step(self._st, p.J_n, 0.0, p.omega_q, float(u), 0.0,
                                                float(theta_dot), float(dt), float(tau_max))
        return tau_m
