"""The plant and the port cases the passivity test modules share (Table I, 100 Hz cut-off)."""

from __future__ import annotations

import math

from mrfob_control.core.passivity import (
    Case,
    ControlOpen,
    EnvironmentLocked,
    FrictionFree,
    SpringEndFree,
)

J_M, K, WQ = 0.14, 58.0, 2 * math.pi * 100  # J_m [kg m^2], k [N m/rad], omega_q [rad/s]
ENV_OPEN = Case('environment', control=ControlOpen(), friction=FrictionFree())
CTRL_LOCKED = Case('control', environment=EnvironmentLocked(), friction=FrictionFree())
FRIC_LOCKED = Case('friction', environment=EnvironmentLocked(), control=ControlOpen())
FRIC_FREE = Case('friction', environment=SpringEndFree(), control=ControlOpen())
