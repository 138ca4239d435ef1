"""Offline closed-loop runner: actuator + environment + controller at its own rate.

:func:`simulate` runs one closed loop and returns an :class:`OfflineResult` of numpy arrays
sampled at the controller ticks; :func:`simulate_batch` runs many parameter sets in parallel
and returns only summaries. Both call the jitted kernels of :mod:`.kernels`, which in turn call
the same step functions the one-step Python objects (and the ROS nodes) use.

Both refuse, as the controller node does, an MR-FOB set whose sampled loop is unstable at the
run's timing (:func:`check_loop`, ValueError with the pole and the bound), unless
``allow_unstable``: a study of instability (``benchmarks/sampled_rate.py``) asks for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
import math

import numpy as np

from mrfob_control.core.compensation import N_CTRL_STATE, ControllerParams
from mrfob_control.core.passivity import loop_stability, LoopStability, LoopTiming, SystemParams
from mrfob_control.core.reference import ReferenceProfile, evaluate
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentSchedule
from mrfob_control.core.friction import NoFriction
from mrfob_sim.core.integrator import DEFAULT_DT, N_STATE, coupling_code, n_substeps
from mrfob_control.core.validation import require_positive
from mrfob_tools.offline.kernels import FIELDS, N_FIELDS, SUMMARY, closed_loop, \
    closed_loop_batch

__all__ = ['OfflineResult', 'PlantSetup', 'check_loop', 'simulate', 'simulate_batch']


@dataclass(frozen=True)
class PlantSetup:
    """Everything about the simulated plant and the time base of a run."""

    actuator: ActuatorParams  # J_m, k, tau_max
    friction: object  # a friction object of mrfob_control.core.friction
    environment: EnvironmentSchedule  # environment(s) and switch times
    duration: float  # simulated time [s]
    controller_period: float  # T [s]
    h: float = DEFAULT_DT  # RK4 step [s]
    coupling: str = 'monolithic'  # one of mrfob_sim.core.integrator.COUPLINGS
    delay: bool = False  # one-sample computation delay of tau_m
    velocity_given: bool = True  # the controller receives the true theta_dot

    def __post_init__(self) -> None:
        """Validate durations, step ratio and coupling name."""
        require_positive('duration', self.duration)
        n_substeps(self.controller_period, self.h)
        coupling_code(self.coupling)

    @property
    def n_ticks(self) -> int:
        """Number of controller ticks in ``duration``."""
        return int(math.floor(self.duration / self.controller_period + 1e-9)) + 1

    @property
    def t(self) -> np.ndarray:
        """Controller tick times [s]."""
        return np.arange(self.n_ticks) * self.controller_period


@dataclass(frozen=True)
class OfflineResult:
    """Time series of one closed-loop run at the controller ticks (units in FIELDS docs).

    t [s]; tau_ref, tau_e, tau_err = tau_ref - tau_e, tau_m (applied), u, tau_frc_hat,
    tau_frc [N m]; theta, q [rad]; theta_dot (true), theta_dot_used (by the controller),
    q_dot [rad/s]; E_frc, E_MRFOB, eps_frc = E_frc - E_MRFOB [J] (eqs. 19-20).
    """

    t: np.ndarray
    tau_ref: np.ndarray
    tau_e: np.ndarray
    tau_err: np.ndarray
    tau_m: np.ndarray
    u: np.ndarray
    tau_frc_hat: np.ndarray
    tau_frc: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_dot_used: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    E_frc: np.ndarray
    E_MRFOB: np.ndarray
    eps_frc: np.ndarray
    label: str = ''

    @property
    def fields(self) -> tuple[str, ...]:
        """Names of the array fields."""
        return FIELDS


def _reference_at_ticks(reference, t: np.ndarray) -> np.ndarray:
    if isinstance(reference, ReferenceProfile):
        values = evaluate(reference, t)
    else:
        values = reference
    arr = np.ascontiguousarray(np.broadcast_to(np.asarray(values, dtype=float), t.shape))
    if not np.all(np.isfinite(arr)):
        msg = 'tau_ref contains non-finite values'
        raise ValueError(msg)
    return arr


def _plant_arrays(plant: PlantSetup):
    friction = NoFriction() if plant.friction is None else plant.friction
    env_t, env_p = plant.environment.as_arrays()
    return (plant.actuator.as_array(), int(friction.code), friction.as_array(), env_t, env_p,
            n_substeps(plant.controller_period, plant.h), coupling_code(plant.coupling))


def check_loop(plant: PlantSetup, controller: ControllerParams) -> LoopStability | None:
    """Return the stability of the sampled loop this run closes (None: not an MR-FOB).

    The rule of the controller node (:func:`mrfob_control.core.passivity.loop_stability`,
    spring end free and environment locked, no friction) with the run's own J_m and k, period,
    delay (the observer integrates its own command here) and velocity source.
    """
    if controller.compensation != 'mrfob':
        return None
    velocity = 'given' if plant.velocity_given and controller.velocity == 'given' \
        else 'estimated'
    timing = LoopTiming(plant.controller_period, delay=1 if plant.delay else 0,
                        velocity=velocity, omega_v=controller.velocity_params.omega_v)
    a = plant.actuator
    return loop_stability(SystemParams(J_m=a.J_m, k=a.k, J_r=controller.J_r, f_r=controller.f_r,
                                       omega_q=controller.omega_q), controller.pd, timing)


def _refuse_unstable(plant: PlantSetup, controller: ControllerParams, where: str = '') -> None:
    verdict = check_loop(plant, controller)
    if verdict is not None and not verdict.stable:
        msg = f'{where}{verdict.reason} (allow_unstable=True runs it anyway)'
        raise ValueError(msg)


def simulate(plant: PlantSetup, controller: ControllerParams, reference,
             label: str = '', x0: np.ndarray | None = None, *,
             allow_unstable: bool = False) -> OfflineResult:
    """Run one closed loop from rest (or ``x0``) and return the recorded time series.

    ``reference`` is a ReferenceProfile (evaluated at the ticks) or an array of tau_ref [N m]
    per tick (length ``plant.n_ticks``). An MR-FOB set whose sampled loop is unstable
    (:func:`check_loop`) raises ValueError unless ``allow_unstable``.
    """
    if not allow_unstable:
        _refuse_unstable(plant, controller, f'{label}: ' if label else '')
    t = plant.t
    tau_ref = _reference_at_ticks(reference, t)
    act_p, fr_code, fr_p, env_t, env_p, n_sub, coupling = _plant_arrays(plant)
    x = np.zeros(N_STATE) if x0 is None else np.asarray(x0, dtype=float).copy()
    rec = np.empty((N_FIELDS, t.shape[0]))
    cs = np.zeros(N_CTRL_STATE)
    closed_loop(x, act_p, fr_code, fr_p, env_t, env_p, controller.as_array(), cs, tau_ref,
                plant.controller_period, n_sub, coupling, bool(plant.delay),
                bool(plant.velocity_given), rec)
    return OfflineResult(**{name: rec[i] for i, name in enumerate(FIELDS)}, label=label)


def simulate_batch(plant: PlantSetup, controllers: Sequence[ControllerParams], reference,
                   actuators: Sequence[ActuatorParams] | None = None,
                   frictions: Sequence[object] | None = None, *,
                   allow_unstable: bool = False) -> dict[str, np.ndarray]:
    """Run one loop per parameter set in parallel; return summary arrays by name (SUMMARY).

    ``actuators``/``frictions`` optionally vary the plant per set (same friction model kind);
    otherwise ``plant``'s values are used for all sets. A set whose sampled loop is unstable
    raises ValueError naming its index, unless ``allow_unstable``.
    """
    n = len(controllers)
    if n == 0:
        msg = 'simulate_batch needs at least one controller parameter set'
        raise ValueError(msg)
    if not allow_unstable:
        for i, c in enumerate(controllers):
            a = plant.actuator if actuators is None or i >= len(actuators) else actuators[i]
            _refuse_unstable(replace(plant, actuator=a), c,
                             f'controller set {i}: ')
    t = plant.t
    tau_ref = _reference_at_ticks(reference, t)
    act_p, fr_code, fr_p, env_t, env_p, n_sub, coupling = _plant_arrays(plant)
    cp = np.ascontiguousarray(np.stack([c.as_array() for c in controllers]))
    if actuators is None:
        act2 = np.ascontiguousarray(np.tile(act_p, (n, 1)))
    else:
        act2 = np.ascontiguousarray(np.stack([a.as_array() for a in actuators]))
    if frictions is None:
        fr2 = np.ascontiguousarray(np.tile(fr_p, (n, 1)))
    else:
        codes = {int(f.code) for f in frictions}
        if codes != {fr_code}:
            msg = 'all frictions of a batch must be of the plant friction model kind'
            raise ValueError(msg)
        fr2 = np.ascontiguousarray(np.stack([f.as_array() for f in frictions]))
    if act2.shape[0] != n or fr2.shape[0] != n:
        msg = 'actuators/frictions must have one entry per controller parameter set'
        raise ValueError(msg)
    out = closed_loop_batch(np.zeros(N_STATE), act2, fr_code, fr2, env_t, env_p, cp, tau_ref,
                            plant.controller_period, n_sub, coupling, bool(plant.delay),
                            bool(plant.velocity_given))
    return {name: out[:, i].copy() for i, name in enumerate(SUMMARY)}
