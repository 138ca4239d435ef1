"""What holds for friction: the map theta' -> tau_net = tau_frc - tau_frc_hat the loop still sees.

The friction-port admittances the paper prints (12), (13), (16) do not follow from eqs. (1)-(2)
(docs/passivity.md); what does follow is a statement about the friction that remains after
compensation. With eq. (1), tau_m - tau_e = J_m s theta' + tau_frc, so eq. (2) gives

    tau_frc_hat = Q(s) [(tau_m - tau_e) - (J_r s + f_r) theta']
                = Q(s) tau_frc + Q(s) ((J_m - J_r) s - f_r) theta'

and the net friction torque acting on the motor is

    tau_net = tau_frc - tau_frc_hat = (1 - Q(s)) tau_frc + H(s) theta',
    H(s)    = Q(s) ((J_r - J_m) s + f_r) = omega_q ((J_r - J_m) s + f_r) / (s + omega_q).

- The compensation's own part H is positive real iff J_r >= J_m and f_r >= 0:
  Re H(j w) = omega_q [f_r omega_q + (J_r - J_m) w^2] / (w^2 + omega_q^2). With J_r < J_m it
  generates energy above w_c = sqrt(f_r omega_q / (J_m - J_r)) (at every w for f_r = 0).
- With viscous friction tau_frc = f_m theta' the whole map is
  G(s) = (f_m s + omega_q ((J_r - J_m) s + f_r)) / (s + omega_q), passive iff f_r >= 0 and
  f_m >= (J_m - J_r) omega_q: exactly Lemma 4's condition (17), reached from the friction side.
- For nonlinear friction the part (1 - Q) tau_frc, the high-frequency remainder of friction, is
  not a passive map of theta' in general; no frequency-domain verdict covers it.
- The energy this map absorbs is the paper's balance: int theta' tau_net dt = E_frc - E_MR-FOB
  = eps_frc (eqs. 19-20). Fig. 4's eps_frc(t) >= 0 is therefore the passivity test of this map
  along the run; its linear part H alone can be checked in closed form (above), and it is what
  turns eps_frc negative for J_r = 0.9 J_m as the chirp's frequency rises.

All units SI: J [kg m^2], f [N m s/rad], omega_q [rad/s]; the map is an impedance in
N m s/rad.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from mrfob_control.core.validation import require_nonnegative, require_positive

from .port import positivity

__all__ = ['NetFrictionVerdict', 'check_net_friction', 'net_friction_tf']


def net_friction_tf(J_m: float, J_r: float, f_r: float, omega_q: float,
                    f_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Return (num, den), descending in s, of theta' -> tau_net for viscous friction f_m.

    f_m = 0 gives the compensation's own part H(s) (see the module docstring).
    """
    for name, value in (('J_m', J_m), ('J_r', J_r), ('omega_q', omega_q)):
        require_positive(name, value)
    require_nonnegative('f_r', f_r)
    require_nonnegative('f_m', f_m)
    num = np.array([f_m + omega_q * (J_r - J_m), omega_q * f_r])
    den = np.array([1.0, omega_q])
    return num, den


@dataclass(frozen=True)
class NetFrictionVerdict:
    """Passivity of theta' -> tau_net (viscous friction f_m; 0: the compensation part H)."""

    passive: bool
    condition: str  # the closed-form condition and whether it holds
    min_re: float  # inf over w of Re G(j w) [N m s/rad]
    crossover: float | None  # w [rad/s] above which Re G < 0 (None: never)

    def describe(self) -> str:
        """Return a one-line summary."""
        state = 'passive' if self.passive else 'NOT passive'
        where = '' if self.crossover is None else \
            f'; generates energy above w = {self.crossover:.4g} rad/s'
        return f"net friction theta' -> tau_frc - tau_frc_hat: {state} ({self.condition}" \
               f'{where}; min Re = {self.min_re:.4g} N m s/rad)'


def check_net_friction(J_m: float, J_r: float, f_r: float, omega_q: float,
                       f_m: float = 0.0) -> NetFrictionVerdict:
    """Decide the passivity of theta' -> tau_net exactly (positivity test of the port models).

    The closed-form condition, f_r >= 0 and f_m + omega_q (J_r - J_m) >= 0, is stated; the
    decision is the same exact polynomial test the port verdicts use, so the two agree.
    """
    num, den = net_friction_tf(J_m, J_r, f_r, omega_q, f_m)
    pos = positivity(num, den)
    lead = f_m + omega_q * (J_r - J_m)
    condition = (f'f_m + omega_q (J_r - J_m) = {lead:.4g} N m s/rad '
                 f'{">=" if lead >= 0 else "<"} 0, f_r = {f_r:g} >= 0')
    # Re G(j w) = [omega_q^2 f_r + lead w^2] / (w^2 + omega_q^2): monotone in w^2, so its
    # infimum is at w = 0 or w -> inf.
    min_re = min(f_r, lead)
    crossover = math.sqrt(omega_q ** 2 * f_r / -lead) if lead < 0 else None
    return NetFrictionVerdict(pos.nonnegative, condition, float(min_re), crossover)
