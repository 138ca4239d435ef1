"""Series-elastic actuator of paper eq. (1).

    J_m theta_ddot = tau_m - tau_e - tau_frc,     tau_e = k (theta - q)

theta [rad] motor angle, q [rad] joint/environment angle, tau_m [N m] motor torque at the
output shaft (clamped to +-tau_max), tau_frc [N m] friction (see :mod:`friction`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from numba import njit
import numpy as np

from mrfob_control.core.friction import friction_state_derivative, friction_torque
from mrfob_control.core.table_i import TABLE_I
from mrfob_control.core.validation import quantity, validate_fields

__all__ = [
    'ActuatorParams',
    'actuator_derivative',
    'spring_torque',
]

# Layout of the actuator parameter vector passed to kernels.
A_J_M = 0  # actuator inertia J_m [kg m^2]
A_K = 1  # series spring stiffness k [N m/rad]
A_TAU_MAX = 2  # motor torque limit [N m] (inf: none)
N_ACT_PARAMS = 3


@dataclass(frozen=True)
class ActuatorParams:
    """Parameters of eq. (1); defaults are Table I."""

    J_m: float = quantity(TABLE_I['validation']['J_m'], 'kg m^2',
                          'actuator (reflected) inertia J_m', gt=0.0)
    k: float = quantity(TABLE_I['validation']['k'], 'N m/rad', 'series spring stiffness k',
                        gt=0.0)
    tau_max: float = quantity(math.inf, 'N m', 'motor torque limit |tau_m| <= tau_max',
                              gt=0.0, allow_inf=True)

    def __post_init__(self) -> None:
        """Validate: J_m > 0, k > 0 finite; tau_max > 0 (inf allowed)."""
        validate_fields(self)

    def as_array(self) -> np.ndarray:
        """Return the kernel parameter vector [J_m, k, tau_max]."""
        return np.array([self.J_m, self.k, self.tau_max], dtype=float)


@njit(cache=True)
def spring_torque(theta, q, k):
    """Return the series-spring torque tau_e = k (theta - q) [N m] (eq. 1)."""
    return k * (theta - q)


@njit(cache=True)
def actuator_derivative(theta_dot, z, tau_m, tau_e, J_m, fr_code, fr_p):
    """Return (theta_ddot, z_dot, tau_frc, power) of eq. (1) for the applied tau_m, tau_e.

    ``power = theta_dot * tau_frc`` [W] is the integrand of E_frc (eq. 19); z is the friction
    model's internal state (LuGre bristle deflection, unused otherwise).
    """
    tau_frc = friction_torque(fr_code, fr_p, theta_dot, z, tau_m - tau_e)
    theta_ddot = (tau_m - tau_e - tau_frc) / J_m
    z_dot = friction_state_derivative(fr_code, fr_p, theta_dot, z)
    return theta_ddot, z_dot, tau_frc, theta_dot * tau_frc
