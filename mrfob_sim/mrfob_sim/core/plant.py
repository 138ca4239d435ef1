"""One-step-at-a-time plant objects around the jitted RK4 kernels (used by nodes and tests).

:class:`Plant` integrates the coupled actuator-environment state (monolithic coupling);
:class:`ActuatorSim` and :class:`EnvironmentSim` integrate one side each with the split
couplings of :mod:`integrator`, so that two lockstep processes reproduce the offline runner's
split coupling exactly (same kernels, same operation order).
"""

from __future__ import annotations

import numpy as np

from mrfob_control.core.limits import saturate
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_control.core.friction import NoFriction, friction_torque
from mrfob_sim.core.integrator import (
    COUPLING_MONOLITHIC,
    DEFAULT_DT,
    N_STATE,
    X_Q,
    X_Q_DOT,
    X_THETA,
    X_THETA_DOT,
    X_Z,
    coupling_code,
    integrate_period,
    n_substeps,
    advance_actuator,
    advance_environment,
    split_coefficients,
)
from mrfob_control.core.validation import require_positive

__all__ = ['ActuatorSim', 'EnvironmentSim', 'Plant', 'split_coefficients']


class Plant:
    """Coupled actuator (eq. 1) + environment integrated by RK4 with tau_m held over dt.

    ``step(tau_m, dt)`` advances by dt [s] in RK4 sub-steps of h [s] (dt must be a multiple of
    h); the environment in effect at the start of the step is used for the whole step.
    """

    def __init__(self, actuator: ActuatorParams, friction=None,
                 environment: EnvironmentSchedule | None = None, h: float = DEFAULT_DT,
                 x0: np.ndarray | None = None) -> None:
        """Build the plant; ``x0`` is the initial state (layout of :mod:`integrator`)."""
        if environment is None:
            msg = 'an EnvironmentSchedule is required'
            raise ValueError(msg)
        self.actuator = actuator
        self.friction = NoFriction() if friction is None else friction
        self.environment = environment
        self.h = require_positive('h', h)
        self._x0 = np.zeros(N_STATE) if x0 is None else np.asarray(x0, dtype=float).copy()
        self._act_p = actuator.as_array()
        self._fr_p = self.friction.as_array()
        self._env_t, self._env_p = environment.as_arrays()
        self.reset()

    def reset(self) -> None:
        """Return to the initial state and t = 0."""
        self.x = self._x0.copy()
        self.t = 0.0
        self._tau_m = 0.0

    @property
    def tau_e(self) -> float:
        """Spring torque tau_e = k (theta - q) [N m]."""
        return self.actuator.k * (self.x[X_THETA] - self.x[X_Q])

    @property
    def tau_frc(self) -> float:
        """Friction torque at the current state for the last applied tau_m [N m]."""
        return friction_torque(self.friction.code, self._fr_p, self.x[X_THETA_DOT], self.x[X_Z],
                               self._tau_m - self.tau_e)

    def step(self, tau_m: float, dt: float) -> np.ndarray:
        """Apply tau_m [N m] (clamped to +-tau_max) for dt [s]; return the new state."""
        n = n_substeps(dt, self.h)
        tau = saturate(float(tau_m), self.actuator.tau_max)
        self._tau_m = tau
        J_e, d_e, k_e = self._env_p[self.environment.index_at(self.t + 1e-6 * dt)]
        integrate_period(self.x, tau, self._act_p, self.friction.code, self._fr_p, J_e, d_e,
                         k_e, self.h, n, COUPLING_MONOLITHIC)
        self.t += dt
        return self.x.copy()


class ActuatorSim:
    """Actuator side of a split coupling: integrates theta, theta_dot, z, E_frc over dt.

    The environment side's (q, q_dot) at the start of the period is passed in; the spring
    torque is formed as the chosen split coupling says (:func:`split_coefficients`).
    """

    def __init__(self, actuator: ActuatorParams, friction=None, coupling: str = 'split_hold',
                 h: float = DEFAULT_DT) -> None:
        """Build the actuator simulator; ``coupling`` is a split coupling name."""
        self.coupling = coupling_code(coupling)
        if self.coupling == COUPLING_MONOLITHIC:
            msg = 'ActuatorSim needs a split coupling, not monolithic'
            raise ValueError(msg)
        self.actuator = actuator
        self.friction = NoFriction() if friction is None else friction
        self.h = require_positive('h', h)
        self._act_p = actuator.as_array()
        self._fr_p = self.friction.as_array()
        self.reset()

    def reset(self) -> None:
        """Return to rest at theta = 0."""
        self.x = np.zeros(N_STATE)
        # Compile (or load from the numba cache) the kernels now, not in the first real-time
        # step: a first compile takes seconds, which a plant on wall time would lose.
        self.advance(0.0, 0.0, 0.0, 0)
        self.friction.torque(0.0)

    def step(self, tau_m: float, q: float, q_dot: float, dt: float) -> np.ndarray:
        """Apply tau_m [N m] for dt [s] given the partner's q [rad], q_dot [rad/s] at t_k."""
        self.advance(tau_m, q, q_dot, n_substeps(dt, self.h))
        return self.x.copy()

    def advance(self, tau_m: float, q: float, q_dot: float, n: int) -> None:
        """Apply tau_m [N m] for n RK4 steps h given the partner's q, q_dot at their start."""
        tau = saturate(float(tau_m), self.actuator.tau_max)
        x = self.x
        c0, c1, c2, _, _, _ = split_coefficients(self.coupling, self.actuator.k, x[X_THETA],
                                                 x[X_THETA_DOT], q, q_dot)
        advance_actuator(x, tau, c0, c1, c2, self._act_p, self.friction.code, self._fr_p,
                         self.h, int(n))


class EnvironmentSim:
    """Environment side of a split coupling: integrates q, q_dot over dt."""

    def __init__(self, k: float, environment: EnvironmentSchedule, coupling: str = 'split_hold',
                 h: float = DEFAULT_DT) -> None:
        """Build the environment simulator; k [N m/rad] is the series spring stiffness."""
        self.coupling = coupling_code(coupling)
        if self.coupling == COUPLING_MONOLITHIC:
            msg = 'EnvironmentSim needs a split coupling, not monolithic'
            raise ValueError(msg)
        self.k = require_positive('k', k)
        self.environment = environment
        self.h = require_positive('h', h)
        self._env_t, self._env_p = environment.as_arrays()
        self.reset()

    def reset(self) -> None:
        """Return to rest at q = 0, t = 0."""
        self.x = np.zeros(N_STATE)
        self.t = 0.0
        self.advance(0.0, 0.0, 0)  # compile the kernels now (see ActuatorSim.reset)

    def step(self, theta: float, theta_dot: float, dt: float) -> np.ndarray:
        """Advance dt [s] given the partner's theta [rad], theta_dot [rad/s] at t_k."""
        self._integrate(theta, theta_dot, n_substeps(dt, self.h), dt)
        self.t += dt
        return self.x.copy()

    def advance(self, theta: float, theta_dot: float, n: int) -> None:
        """Advance n RK4 steps h given the partner's theta, theta_dot at their start."""
        self._integrate(theta, theta_dot, int(n), n * self.h)
        self.t += n * self.h

    def _integrate(self, theta: float, theta_dot: float, n: int, span: float) -> None:
        x = self.x
        _, _, _, d0, d1, d2 = split_coefficients(self.coupling, self.k, theta, theta_dot,
                                                 x[X_Q], x[X_Q_DOT])
        J_e, d_e, k_e = self._env_p[self.environment.index_at(self.t + 1e-6 * span)]
        advance_environment(x, d0, d1, d2, J_e, d_e, k_e, self.h, n)

    def set_environment(self, params: EnvironmentParams) -> None:
        """Render ``params`` from the current time on, replacing the rest of the schedule.

        Used for a live change (e.g. ``ros2 param set``): an explicit change wins over the
        switches the schedule still had ahead.
        """
        times = [t for t in self.environment.times if t <= self.t]
        kept = list(self.environment.params[:len(times)])
        if times and abs(times[-1] - self.t) <= 1e-12:
            kept[-1] = params
        else:
            times.append(self.t)
            kept.append(params)
        self.environment = EnvironmentSchedule(tuple(times), tuple(kept))
        self._env_t, self._env_p = self.environment.as_arrays()

    def params_over(self, span: float) -> np.ndarray:
        """[J_e, d_e, k_e] that :meth:`advance` renders over the next ``span`` [s] (a row)."""
        return self._env_p[self.environment.index_at(self.t + 1e-6 * span)]

    def active(self, dt: float) -> EnvironmentParams:
        """Environment that :meth:`step` renders over the next period of dt [s]."""
        return self.environment.params[self.environment.index_at(self.t + 1e-6 * dt)]
