"""The arm plant as the simulated plants' drivers drive a plant: PlantJoints' advance and step.

The real-time and lockstep drivers of :mod:`mrfob_sim.plant_timing` advance a plant through
the interface of :class:`~mrfob_sim.core.joints.PlantJoints`: ``advance(taus, starts,
n_pieces, n, n_on, max_age)`` for a real-time period (pieces of constant torque, each command
from the RK4 step after its arrival, joint j with torque for its first ``n_on[j]`` steps, then
0 N m), ``step(taus, n)`` for a lockstep period, and after either ``applied`` (the mean torque
of the period) and ``truth`` (the state at its start). :class:`ArmJoints` gives
:class:`~mrfob_sim.core.arm.plant.ArmPlant` that interface (:meth:`ArmPlant.advance_pieces`,
one kernel call), so the arm node runs on the same drivers as the one-joint actuator node.
The surface, the arm's environment, is part of the plant: there is no partner over topics
(``partner`` and ``age0`` exist for the interface and are never read).
"""

from __future__ import annotations

import numpy as np

from mrfob_sim.core.arm.kernels import T_E_FRC, T_TAU_FRC, T_TAU_S, T_Z
from mrfob_sim.core.arm.plant import ArmPlant

__all__ = ['ArmJoints', 'T_E_FRC', 'T_TAU_FRC', 'T_TAU_S', 'T_Z']


class ArmJoints:
    """:class:`ArmPlant` with the advance/step interface of the plant drivers (module doc)."""

    def __init__(self, plant: ArmPlant) -> None:
        self.arm = plant
        self.n = plant.n
        self.h = plant.h
        self.truth = np.zeros((4, self.n))  # rows T_*: at the start of the last period
        self.applied = np.zeros(self.n)  # mean torque over the last period [N m]
        self.partner = np.zeros((self.n, 2))  # (the interface's; the surface is in the plant)
        self.age0 = np.full(self.n, -1.0)
        self._one = np.zeros(1, dtype=np.int64)
        self._all_on = np.zeros(self.n, dtype=np.int64)
        self._taus = np.zeros((1, self.n))
        # Compile (or load from numba's cache) the kernel now, not in a first real-time period:
        # a period of no steps changes no state.
        plant.advance_pieces(0, self._one, self._taus, 1, self._all_on, self.truth, self.applied)

    def advance(self, taus: np.ndarray, starts: np.ndarray, n_pieces: int, n: int,
                n_on: np.ndarray, max_age: float = 0.0) -> None:
        """Advance n RK4 steps of h in pieces (real time; ``max_age`` has no use here)."""
        self.arm.advance_pieces(n, starts, taus, n_pieces, n_on, self.truth, self.applied)

    def step(self, taus: np.ndarray, n: int) -> None:
        """Lockstep: every joint with its command for the whole n steps."""
        self._taus[0] = taus
        self._all_on[:] = n
        self.arm.advance_pieces(n, self._one, self._taus, 1, self._all_on, self.truth,
                                self.applied)
