"""Torque limits shared by the controller, the simulated actuator and the offline loop."""

from __future__ import annotations

from numba import njit

__all__ = ['saturate']


@njit(cache=True)
def saturate(tau, tau_max):
    """Return tau clamped to [-tau_max, tau_max] [N m] (NaN stays NaN)."""
    if tau > tau_max:
        return tau_max
    if tau < -tau_max:
        return -tau_max
    return tau
