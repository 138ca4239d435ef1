"""N simulated series-elastic actuators, and their environments, advanced in one kernel call.

Joint j is the plant of eq. (1) with its own parameters and friction model,

    J_m theta'' = tau_m - tau_e - tau_frc,   tau_e = k (theta - q),

and, when its environment is integrated here too (``linked``: the actuator and environment
nodes share a process), J_e q'' + d_e q' + k_e q = tau_e. Otherwise the spring's other end
is the partner's (q, q') received over topics, extrapolated along q' when the coupling says
so (:mod:`mrfob_sim.core.integrator`). The states of all joints are the rows of one array
(layout ``X_*``), so that a period costs one Python-to-numba call whatever the number of
joints; each row runs the very kernels of :mod:`integrator` in the same order as the
one-joint simulators (:class:`~mrfob_sim.core.plant.ActuatorSim`,
:class:`~mrfob_sim.core.plant.EnvironmentSim`) and the offline runner, so a lockstep run
equals the offline runner bit for bit, linked or over topics.

A period is split into pieces of constant torque (a command applies from the RK4 step after
its arrival, :mod:`mrfob_sim.actuator_node`), each integrated from the state at its start;
``n_on`` steps per joint run with torque, the rest of the period at 0 N m (a cut).
"""

from __future__ import annotations

from collections.abc import Sequence

from numba import njit
import numpy as np

from mrfob_control.core.friction import friction_torque, N_PARAMS
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.integrator import (
    advance_actuator,
    advance_environment,
    COUPLING_MONOLITHIC,
    COUPLING_SPLIT_EXTRAPOLATE,
    coupling_code,
    N_STATE,
    rk4_coupled,
    split_coefficients,
    X_E_FRC,
    X_Q,
    X_Q_DOT,
    X_THETA,
    X_THETA_DOT,
    X_Z,
)

__all__ = ['PlantJoints', 'T_TAU_FRC', 'T_Z', 'T_E_FRC', 'T_TAU_E']

# Columns of the truth rows (at the start of the period): tau_frc [N m], z [rad], E_frc [J],
# tau_e [N m].
T_TAU_FRC, T_Z, T_E_FRC, T_TAU_E = 0, 1, 2, 3
N_TRUTH = 4


@njit(cache=True)
def _advance(x, tau, q, q_dot, n, act_p, fr_code, fr_p, env_p, env_k, coupling, linked, h):
    """Advance one joint's row x by n RK4 steps with tau held (partner q, q_dot at the start)."""
    if n <= 0:
        return
    if linked:
        if coupling == COUPLING_MONOLITHIC:
            for _ in range(n):
                rk4_coupled(x, tau, act_p, fr_code, fr_p, env_p[0], env_p[1], env_p[2], h)
            return
        th, thd, qq, qd = x[X_THETA], x[X_THETA_DOT], x[X_Q], x[X_Q_DOT]
        c0, c1, c2, _, _, _ = split_coefficients(coupling, act_p[1], th, thd, qq, qd)
        _, _, _, d0, d1, d2 = split_coefficients(coupling, env_k, th, thd, qq, qd)
        advance_actuator(x, tau, c0, c1, c2, act_p, fr_code, fr_p, h, n)
        advance_environment(x, d0, d1, d2, env_p[0], env_p[1], env_p[2], h, n)
        return
    c0, c1, c2, _, _, _ = split_coefficients(coupling, act_p[1], x[X_THETA], x[X_THETA_DOT],
                                             q, q_dot)
    advance_actuator(x, tau, c0, c1, c2, act_p, fr_code, fr_p, h, n)


@njit(cache=True)
def advance_joints(x, act_p, fr_code, fr_p, env_p, env_k, coupling, linked, h, n, starts,
                   taus, n_pieces, n_on, partner, age0, max_age, truth, applied):
    """Advance every joint over one period of n RK4 steps h [s] (in place).

    Pieces i = 0 .. n_pieces-1 start at step ``starts[i]`` (starts[0] = 0) with the torques
    ``taus[i, j]`` [N m] (already clamped); joint j has torque for its first ``n_on[j]``
    steps and 0 N m after. Not linked, ``partner[j]`` = (q, q_dot) of the partner's newest
    state, ``age0[j]`` [s] its age at the period's start (< 0: not extrapolated), at most
    ``max_age``. Writes ``truth[j]`` (columns ``T_*``: the friction torque for the first
    piece's torque, z, E_frc, tau_e at the period's start) and ``applied[j]``, the mean torque
    over the period [N m].
    """
    n_joints = x.shape[0]
    extrapolate = coupling == COUPLING_SPLIT_EXTRAPOLATE
    for j in range(n_joints):
        row = x[j]
        impulse = 0.0
        q = q_dot = 0.0
        for i in range(n_pieces):
            k0 = starts[i]
            k1 = starts[i + 1] if i + 1 < n_pieces else n
            end = min(k1, n_on[j])
            tau = taus[i, j] if end > k0 else 0.0
            if i == 0 or end > k0:
                q, q_dot = _partner(row, linked, partner[j, 0], partner[j, 1], age0[j],
                                    k0 * h, max_age, extrapolate)
            if i == 0:
                tau_e = act_p[j, 1] * (row[X_THETA] - q)
                truth[j, T_TAU_FRC] = friction_torque(fr_code[j], fr_p[j], row[X_THETA_DOT],
                                                      row[X_Z], tau - tau_e)
                truth[j, T_Z] = row[X_Z]
                truth[j, T_E_FRC] = row[X_E_FRC]
                truth[j, T_TAU_E] = tau_e
            if end > k0:
                _advance(row, tau, q, q_dot, end - k0, act_p[j], fr_code[j], fr_p[j],
                         env_p[j], env_k[j], coupling, linked, h)
                impulse += tau * (end - k0)
        cut = max(n_on[j], 0)
        if n > cut:
            q, q_dot = _partner(row, linked, partner[j, 0], partner[j, 1], age0[j], cut * h,
                                max_age, extrapolate)
            _advance(row, 0.0, q, q_dot, n - cut, act_p[j], fr_code[j], fr_p[j], env_p[j],
                     env_k[j], coupling, linked, h)
        applied[j] = impulse / n if n > 0 else 0.0


@njit(cache=True)
def _partner(row, linked, q, q_dot, age0, t_rel, max_age, extrapolate):
    """(q, q_dot) of the spring's other end at t_rel [s] into the period."""
    if linked:
        return row[X_Q], row[X_Q_DOT]
    if extrapolate and age0 >= 0.0:
        age = min(age0 + t_rel, max_age)
        return q + q_dot * age, q_dot
    return q, q_dot


class PlantJoints:
    """The plants of N joints as arrays (see the module docstring)."""

    def __init__(self, actuators: Sequence[ActuatorParams], frictions, coupling: str,
                 h: float) -> None:
        """Build N joints at rest; ``frictions`` are friction model objects, one per joint."""
        if len(actuators) != len(frictions) or not actuators:
            msg = f'{len(actuators)} actuators for {len(frictions)} friction models'
            raise ValueError(msg)
        self.n = len(actuators)
        self.coupling = coupling_code(coupling)
        self.h = float(h)
        self.x = np.zeros((self.n, N_STATE))
        self.act_p = np.ascontiguousarray(np.stack([a.as_array() for a in actuators]))
        self.fr_code = np.array([f.code for f in frictions], dtype=np.int64)
        fr_p = np.zeros((self.n, N_PARAMS))
        for j, f in enumerate(frictions):
            fr_p[j] = f.as_array()
        self.fr_p = fr_p
        self.env_p = np.ones((self.n, 3))  # linked: J_e, d_e, k_e in force per joint
        self.env_k = self.act_p[:, 1].copy()  # linked: the environment side's k
        self.linked = False
        self.truth = np.zeros((self.n, N_TRUTH))
        self.applied = np.zeros(self.n)
        self.partner = np.zeros((self.n, 2))  # not linked: the partner's (q, q_dot)
        self.age0 = np.full(self.n, -1.0)  # not linked: their age [s] (< 0: none)
        self._one = np.zeros(1, dtype=np.int64)
        self._all_on = np.zeros(self.n, dtype=np.int64)
        # Compile (or load from numba's cache) now, not in the first real-time period.
        self.advance(np.zeros((1, self.n)), self._one, 1, 0, self._all_on)
        self.x[:] = 0.0

    def advance(self, taus: np.ndarray, starts: np.ndarray, n_pieces: int, n: int,
                n_on: np.ndarray, max_age: float = 0.0) -> None:
        """Advance every joint by n steps of h; see :func:`advance_joints`."""
        advance_joints(self.x, self.act_p, self.fr_code, self.fr_p, self.env_p, self.env_k,
                       self.coupling, self.linked, self.h, n, starts, taus, n_pieces, n_on,
                       self.partner, self.age0, max_age, self.truth, self.applied)

    def step(self, taus: np.ndarray, n: int) -> None:
        """Lockstep: every joint with its torque for the whole n steps (no extrapolation age)."""
        self._all_on[:] = n
        self.advance(taus.reshape(1, self.n), self._one, 1, n, self._all_on)

    @property
    def tau_e(self) -> np.ndarray:
        """Spring torques k (theta - q) at the current state, linked [N m]."""
        return self.act_p[:, 1] * (self.x[:, X_THETA] - self.x[:, X_Q])
