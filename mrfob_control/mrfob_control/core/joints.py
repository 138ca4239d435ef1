"""N joints, each with its own PD + friction compensation, updated in one kernel call per tick.

The paper's architecture extends to a multi-DoF robot "by implementing the MR-FOB schema at
each joint" (Section I): joint i has its own :class:`~mrfob_control.core.compensation.
ControllerParams` (gains, J_r, f_r, omega_q, limits) and state, and nothing couples them.
:class:`JointControllers` keeps the parameters and states of all joints as the rows of two
arrays and runs :func:`~mrfob_control.core.compensation.controller_step_joints` over them, so a
tick costs one Python-to-numba call whatever the number of joints; each row is computed by the
very kernel a single-joint controller and the offline runner use, so joint i of an N-joint
controller equals a single-joint controller with joint i's inputs bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mrfob_control.core.compensation import (
    ControllerParams,
    controller_retune,
    controller_step_joints,
    I_APPLIED,
    I_DT,
    I_DT_SAMPLE,
    I_TAU_E,
    I_TAU_REF,
    I_THETA,
    I_THETA_DOT,
    I_USE_APPLIED,
    I_VALID,
    N_CTRL_STATE,
    N_JOINT_INPUTS,
    S_HAT,
    S_TAU_M,
    S_THETA_DOT,
    S_U,
)

__all__ = ['JointControllers']


class JointControllers:
    """Force controllers of N joints; ``update`` takes and returns arrays in joint order."""

    def __init__(self, params: Sequence[ControllerParams]) -> None:
        """Build one controller per entry of ``params`` (at least one), all at rest."""
        if not params:
            msg = 'at least one joint is needed'
            raise ValueError(msg)
        self.params = list(params)
        n = len(self.params)
        self._cp = np.ascontiguousarray(np.stack([p.as_array() for p in self.params]))
        self._cs = np.zeros((n, N_CTRL_STATE))
        self._out = np.zeros(n)
        # Filled in place by the caller (columns I_*), or by update(): the tick's inputs.
        self.inputs = np.zeros((n, N_JOINT_INPUTS))
        # Compile (or load from the numba cache) the kernel now, not in the first real tick.
        scratch = self.inputs.copy()
        scratch[:, I_DT] = scratch[:, I_DT_SAMPLE] = 1.0
        controller_step_joints(self._cp, np.zeros_like(self._cs), scratch, False, np.zeros(n))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.params)

    def reset(self) -> None:
        """Return every joint's filters and observer to their initial state."""
        self._cs[:] = 0.0

    def set_params(self, i: int, params: ControllerParams) -> None:
        """Give joint i new parameters; an observer change is bumpless (see observer.py)."""
        cp_new = params.as_array()
        controller_retune(self._cs[i], self._cp[i], cp_new)
        self._cp[i] = cp_new
        self.params[i] = params

    def step(self, dt: float | None = None, has_theta_dot: bool = True) -> np.ndarray:
        """Run one tick on :attr:`inputs`; return tau_m [N m] of every joint (a view).

        ``dt`` [s], the time since the last tick, is written into every row as both dt and
        dt_sample (None: each row carries its own in columns ``I_DT``, ``I_DT_SAMPLE``);
        with ``has_theta_dot`` false every joint estimates theta_dot from theta. The
        cheapest call: the caller fills ``inputs`` in place (columns ``I_TAU_REF`` ...
        ``I_DT_SAMPLE`` of :mod:`compensation`; dt > 0 where valid, which :meth:`update`
        checks).
        """
        if dt is not None:
            self.inputs[:, I_DT] = self.inputs[:, I_DT_SAMPLE] = dt
        controller_step_joints(self._cp, self._cs, self.inputs, has_theta_dot, self._out)
        return self._out

    def update(self, tau_ref: np.ndarray, tau_e: np.ndarray, theta: np.ndarray,
               theta_dot: np.ndarray | None, dt: float, tau_applied: np.ndarray | None = None,
               use_applied: np.ndarray | None = None, valid: np.ndarray | None = None
               ) -> np.ndarray:
        """Return tau_m [N m] of every joint (a view, valid until the next tick).

        tau_ref, tau_e [N m], theta [rad], theta_dot [rad/s] (None: estimated from theta for
        every joint): one entry per joint; dt [s] since the last tick; ``tau_applied`` [N m]
        where ``use_applied`` is true replaces the last command in the observer (see
        :meth:`ForceController.update`); a joint whose ``valid`` entry is false commands
        0 N m and holds its observer.
        """
        if not dt > 0.0:
            msg = f'dt = {dt} s must be > 0'
            raise ValueError(msg)
        x = self.inputs
        x[:, I_TAU_REF], x[:, I_TAU_E], x[:, I_THETA] = tau_ref, tau_e, theta
        x[:, I_THETA_DOT] = 0.0 if theta_dot is None else theta_dot
        x[:, I_APPLIED] = 0.0 if tau_applied is None else tau_applied
        x[:, I_USE_APPLIED] = 0.0 if use_applied is None else use_applied
        x[:, I_VALID] = 1.0 if valid is None else valid
        return self.step(dt, theta_dot is not None)

    def hold(self) -> None:
        """Skip a tick for every joint (no input): 0 N m, observers hold."""
        self.inputs[:, I_VALID] = 0.0
        controller_step_joints(self._cp, self._cs, self.inputs, True, self._out)

    @property
    def u(self) -> np.ndarray:
        """PD output u of each joint's last step [N m]."""
        return self._cs[:, S_U]

    @property
    def tau_frc_hat(self) -> np.ndarray:
        """Friction (or DOB disturbance) estimate of each joint's last step [N m]."""
        return self._cs[:, S_HAT]

    @property
    def tau_m(self) -> np.ndarray:
        """Motor torque command of each joint's last step [N m]."""
        return self._cs[:, S_TAU_M]

    @property
    def theta_dot(self) -> np.ndarray:
        """Velocity each joint used in its last step (given or estimated) [rad/s]."""
        return self._cs[:, S_THETA_DOT]
