"""Motor velocity theta_dot: measured (given) or estimated from the encoder angle theta.

Estimator: filtered backward difference of :mod:`filters`,

    theta_dot_hat[k] = a theta_dot_hat[k-1] + (1 - a) (theta[k] - theta[k-1]) / T,
    a = exp(-omega_v T),

a first-order low-pass (cut-off omega_v [rad/s], default 2 pi 200 rad/s) of the backward
difference. It is unbiased on constant-velocity motion and adds a lag of about
1/omega_v + T/2 s. theta_dot_hat = 0 at the first sample (actuator assumed at rest).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from mrfob_control.core.filters import N_FILTER_STATE, lowpass_difference_step
from mrfob_control.core.validation import quantity, validate_fields

__all__ = ['DEFAULT_OMEGA_V', 'VelocityEstimator', 'VelocityParams']

DEFAULT_OMEGA_V = 2.0 * math.pi * 200.0  # velocity filter cut-off [rad/s] (200 Hz)


@dataclass(frozen=True)
class VelocityParams:
    """Velocity estimator setting."""

    omega_v: float = quantity(DEFAULT_OMEGA_V, 'rad/s', 'velocity estimator cut-off omega_v '
                              '(inf: raw backward difference)', gt=0.0, allow_inf=True)

    def __post_init__(self) -> None:
        """Validate: omega_v > 0 (inf allowed)."""
        validate_fields(self)


class VelocityEstimator:
    """One-step estimator: ``update(theta, dt) -> theta_dot_hat`` [rad/s]."""

    def __init__(self, params: VelocityParams | None = None) -> None:
        """Build the estimator."""
        self.params = VelocityParams() if params is None else params
        self._st = np.zeros(N_FILTER_STATE)

    def reset(self) -> None:
        """Forget past samples."""
        self._st[:] = 0.0

    def update(self, theta: float, dt: float) -> float:
        """Return theta_dot_hat [rad/s] from the angle theta [rad] sampled at period dt [s]."""
        return lowpass_difference_step(self._st, 0, float(theta), self.params.omega_v, float(dt))
