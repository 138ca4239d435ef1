"""The paper's parameter sets (Table I): the one place every default value comes from.

Two columns: ``'simulation'`` (Section IV: LuGre friction, eq. 18; MR-FOB cut-off 100 Hz) and
``'validation'`` (Section V: static friction of eq. 21 identified on the test bed; 20 Hz). The
paper quotes the cut-off in Hz; here omega_q is in rad/s (2 pi 20 = 125.66 rad/s). It prints
sigma_0 as "260 N m"; its unit is N m/rad.

The reference inertia of the paper's experiments is J_r = 1.1 J_m ("set 10% higher than the
real J_m to preserve passivity", Sections IV-B and V-B): :data:`J_R_OVER_J_M`.
"""

from __future__ import annotations

import math

__all__ = ['COLUMNS', 'J_R_OVER_J_M', 'TABLE_I', 'reference_inertia']

TABLE_I: dict[str, dict[str, float]] = {
    'simulation': {
        'sigma_0': 260.0,  # bristle stiffness [N m/rad]
        'sigma_1': 0.6,  # bristle damping [N m s/rad]
        'f_m': 0.01,  # viscous friction [N m s/rad]
        'f_s': 0.5,  # stiction [N m]
        'f_c': 0.4,  # Coulomb friction [N m]
        'v_s': 0.1,  # Stribeck velocity [rad/s]
        'J_m': 0.14,  # actuator inertia [kg m^2]
        'k': 58.0,  # spring stiffness [N m/rad]
        'P': 5.0,  # proportional gain [-]
        'D': 0.1,  # derivative gain [s]
        'omega_q': 2.0 * math.pi * 100.0,  # MR-FOB cut-off [rad/s] (100 Hz)
    },
    'validation': {
        'f_m': 0.26,  # viscous friction [N m s/rad]
        'f_s': 0.439,  # stiction [N m]
        'f_c': 0.401,  # Coulomb friction [N m]
        'v_s': 0.01,  # Stribeck velocity [rad/s]
        'J_m': 0.14,  # actuator inertia [kg m^2]
        'k': 58.0,  # spring stiffness [N m/rad]
        'P': 5.0,  # proportional gain [-]
        'D': 0.1,  # derivative gain [s]
        'omega_q': 2.0 * math.pi * 20.0,  # MR-FOB cut-off [rad/s] (20 Hz)
    },
}
# The columns a friction preset names (node presets: mrfob_tools.presets.PRESETS).
COLUMNS = tuple(TABLE_I)

J_R_OVER_J_M = 1.1  # J_r / J_m of the paper's runs [-]


def reference_inertia(preset: str = 'validation') -> float:
    """Return the paper's J_r = 1.1 J_m [kg m^2] for a Table I column."""
    return J_R_OVER_J_M * TABLE_I[preset]['J_m']
