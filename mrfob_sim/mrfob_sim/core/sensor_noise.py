"""Measurement noise of the simulated actuator's sensors, as a real encoder and torque sensor add.

The simulator's state is exact; a real actuator reports

    theta_meas   = theta   + n_theta,       n_theta   ~ N(0, sigma_theta^2)      [rad]
    theta'_meas  = theta'  + n_theta_dot,   n_theta_dot ~ N(0, sigma_theta_dot^2) [rad/s]
    tau_e_meas   = tau_e   + n_tau_e,       n_tau_e   ~ N(0, sigma_tau_e^2)      [N m]

with white, mutually independent noise, one draw per published sample. The applied motor torque
tau_m is the drive's own command (current control, as the paper's ESCON drive in current mode)
and carries no noise here. Typical values: 1e-4 rad (an output-side encoder of about 16 bit per
turn), 5e-3 N m (a series-spring deflection or strain-gauge torque sensor); all 0 by default,
so that runs without noise are unchanged.

The noise only reaches what the sensors report (the ``actuator_state`` topic): the physics, and
the simulated link to the environment node, use the exact state. The draws come from a seeded
generator and are tied to the sample's time stamp: a lockstep state that is re-sent carries the
same noise, so a run stays repeatable however often messages are re-sent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrfob_control.core.validation import quantity, validate_fields

__all__ = ['SensorNoise', 'SensorNoiseParams']


@dataclass(frozen=True)
class SensorNoiseParams:
    """Standard deviations of the white measurement noise; all 0: exact sensors."""

    theta: float = quantity(0.0, 'rad', 'measurement noise (std) on theta', ge=0.0)
    theta_dot: float = quantity(0.0, 'rad/s', 'measurement noise (std) on theta_dot', ge=0.0)
    tau_e: float = quantity(0.0, 'N m', 'measurement noise (std) on tau_e', ge=0.0)
    seed: int = 0  # seed of the noise generator

    def __post_init__(self) -> None:
        """Validate: standard deviations finite and >= 0, seed an integer >= 0."""
        validate_fields(self)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            msg = f'seed = {self.seed!r} must be an integer >= 0'
            raise ValueError(msg)

    @property
    def enabled(self) -> bool:
        """Whether any channel is noisy."""
        return self.theta > 0.0 or self.theta_dot > 0.0 or self.tau_e > 0.0


class SensorNoise:
    """Adds the noise of :class:`SensorNoiseParams` to (theta, theta_dot, tau_e) samples."""

    def __init__(self, params: SensorNoiseParams | None = None) -> None:
        """Build the generator from ``params.seed``."""
        self.params = SensorNoiseParams() if params is None else params
        self._sigma = np.array([self.params.theta, self.params.theta_dot, self.params.tau_e])
        self._rng = np.random.default_rng(self.params.seed)
        self._key = None
        self._draw = np.zeros(3)

    def measure(self, key: int, theta: float, theta_dot: float,
                tau_e: float) -> tuple[float, float, float]:
        """Return the measured (theta [rad], theta_dot [rad/s], tau_e [N m]) of sample ``key``.

        ``key`` identifies the sample (its stamp [ns]); the same key as the previous call
        returns the same noise (a re-sent sample).
        """
        if not self.params.enabled:
            return theta, theta_dot, tau_e
        if key != self._key:
            self._key = key
            self._draw = self._sigma * self._rng.standard_normal(3)
        n = self._draw
        return theta + float(n[0]), theta_dot + float(n[1]), tau_e + float(n[2])
