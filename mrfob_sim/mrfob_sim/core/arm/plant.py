"""The six-joint SEA arm as a plant object: numpy arrays in and out, ``advance(n)`` per tick.

Shaped for a node's tick and for the offline runner alike, with nothing allocated per call:

- input: :attr:`ArmPlant.tau_m`, the motor torque command of every joint [N m], written in
  place by the caller and held over the next ``advance`` (zero-order hold); it is clamped to
  each joint's tau_max as it is applied;
- ``advance(n_steps)``: n RK4 steps of h (:mod:`mrfob_sim.core.arm.kernels`: MuJoCo's
  dynamics, friction and contact in every stage), one Python call;
- outputs, refreshed by ``advance`` (arrays owned by the plant, overwritten in place):
  theta, theta_dot (rotor side), q, q_dot (link side) [rad, rad/s]; tau_s = k (theta - q),
  the joint torque sensor [N m]; tau_frc, the friction the rotor feels (ground truth) [N m];
  E_frc (eq. 19) and E_port = int tau_s q_dot dt, the energy each joint's spring delivered
  to the links [J]; the contact force F, the gap delta and its rate, E_env (energy into the
  surface) and the end effector's position.

The surface switches its stiffness and damping at the times of its
:class:`~mrfob_sim.core.arm.params.SurfaceSchedule`: the surface in effect at the start of an
``advance`` holds for all of it (call with n_steps per controller period, as the one-joint
plant does). A switch while the tool presses in keeps the spring force continuous: the new
plane sits where k_new (-delta_new) = k_old (-delta_old), delta_0 [m] being how far it moved
along the normal (``surface_shift``); the gap ``contact[1]`` is measured to the current plane.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mrfob_sim.core.arm import kernels
from mrfob_sim.core.arm.model import ArmIndex, load_arm_model
from mrfob_sim.core.arm.native import address, FUNCTIONS
from mrfob_sim.core.arm.params import ArmParams, SurfaceParams, SurfaceSchedule

__all__ = ['ArmPlant', 'static_rotor_angles']


def static_rotor_angles(model: mujoco.MjModel, index: ArmIndex, q: np.ndarray) -> np.ndarray:
    """Return theta [rad] that holds the links still at ``q`` against gravity (no contact).

    At rest the springs carry gravity: k (theta - q) = g(q), with g(q) MuJoCo's bias force on
    the links (rotor masses included); the rotors sit on their own axes.
    """
    d = mujoco.MjData(model)
    d.qpos[index.lnk] = q
    d.qpos[index.rot] = q
    mujoco.mj_forward(model, d)
    g = d.qfrc_bias[index.lnk]
    k = model.tendon_stiffness[index.spring]
    return np.asarray(q, dtype=float) + g / k


class ArmPlant:
    """Six SEA joints on a MuJoCo arm touching a switchable surface (see the module doc)."""

    def __init__(self, params: ArmParams | None = None,
                 surface: SurfaceSchedule | None = None) -> None:
        """Build the plant at rest at the contact pose, springs holding gravity."""
        self.params = ArmParams() if params is None else params
        self.surface = (SurfaceSchedule.constant(SurfaceParams(k_e=0.0)) if surface is None
                        else surface)
        self.model, self.index = load_arm_model(self.params)
        self.data = mujoco.MjData(self.model)
        self.h = self.params.h
        n = self.params.n
        self.n = n
        self._rot = np.ascontiguousarray(self.index.rot)
        self._lnk = np.ascontiguousarray(self.index.lnk)
        self._codes = np.array([f.code for f in self.params.frictions], dtype=np.int64)
        self._frp = np.ascontiguousarray(np.stack([f.as_array() for f in self.params.frictions]))
        # Motor torque limits [N m], per joint; written in place for a live change.
        self.tau_max = np.array([a.tau_max for a in self.params.actuators])
        self._surface = np.zeros(3)  # [k_e, d_e, delta_0] in effect
        self._i_surface = -1
        self._w = np.zeros(kernels.N_EXTRA * n + 1)
        self._scratch = np.zeros((15, max(self.model.nv, self._w.shape[0])))
        self._applied = np.zeros(n)
        # Input, written in place by the caller.
        self.tau_m = np.zeros(n)
        # Outputs (overwritten in place): rows of one array, filled by the kernel.
        self._out = np.zeros((kernels.N_OUT, n))
        self.theta = self._out[kernels.O_THETA]
        self.theta_dot = self._out[kernels.O_THETA_DOT]
        self.q = self._out[kernels.O_Q]
        self.q_dot = self._out[kernels.O_Q_DOT]
        self.tau_s = self._out[kernels.O_TAU_S]
        self.tau_frc = self._out[kernels.O_TAU_FRC]
        self.contact = np.zeros(3)  # F [N], delta [m], delta_dot [m/s]
        # The kernels' arguments, built once: views of MjData's arrays and the plant's own.
        d = self.data
        views = (FUNCTIONS, address(self.model), address(d), d.qpos, d.qvel)
        self._tick_args = (
            *views, d.qfrc_applied, d.qfrc_passive, d.ctrl, d.actuator_length,
            d.actuator_velocity, d.qacc_smooth, self._rot, self._lnk, self.tau_m,
            self.tau_max, self._applied, self._codes, self._frp, self._surface, self._w,
            self.h)
        self._pieces_args = self._tick_args[:13] + self._tick_args[14:]  # no tau_m: pieces
        self._first = np.zeros(n)
        self._evaluate_args = (
            *views, d.qfrc_passive, d.ctrl, d.actuator_length, d.actuator_velocity, self._rot,
            self._lnk, self._applied, self._codes, self._frp, self._surface, self._w,
            self._out, self.contact)
        self.reset()

    # -- state --------------------------------------------------------------------------------
    def reset(self, q: np.ndarray | None = None, theta: np.ndarray | None = None) -> None:
        """Return to rest at t = 0 with links at ``q`` and rotors at ``theta`` [rad].

        Defaults: the contact pose, and rotors where the springs hold the links against
        gravity (:func:`static_rotor_angles`).
        """
        q0 = np.asarray(self.params.contact_pose if q is None else q, dtype=float)
        th0 = (static_rotor_angles(self.model, self.index, q0) if theta is None
               else np.asarray(theta, dtype=float))
        mujoco.mj_resetData(self.model, self.data)
        self._steps = 0
        self.data.qpos[self._lnk] = q0
        self.data.qpos[self._rot] = th0
        self._w[:] = 0.0
        self.tau_m[:] = 0.0
        self._applied[:] = 0.0
        self._i_surface = -1
        self._select_surface()
        # Compile (or load from the numba cache) the kernels now, not in a first real tick.
        self.advance(0)

    @property
    def t(self) -> float:
        """Plant time [s]."""
        return float(self.data.time)

    @property
    def z(self) -> np.ndarray:
        """Friction model state per joint (LuGre bristle deflection) [rad] (a view)."""
        return self._w[:self.n]

    @property
    def E_frc(self) -> np.ndarray:
        """Energy dissipated by each joint's friction since reset, eq. (19) [J] (a view)."""
        return self._w[self.n:2 * self.n]

    @property
    def E_port(self) -> np.ndarray:
        """Energy each joint's spring delivered to the links, int tau_s q_dot dt [J] (view)."""
        return self._w[2 * self.n:3 * self.n]

    @property
    def E_env(self) -> float:
        """Energy that went into the surface since reset, int F (-delta_dot) dt [J]."""
        return float(self._w[3 * self.n])

    @property
    def F(self) -> float:
        """Surface force on the end effector along the normal [N] (>= 0)."""
        return float(self.contact[0])

    @property
    def ee_position(self) -> np.ndarray:
        """End-effector position in the world [m] (a view of MuJoCo's data)."""
        return self.data.site_xpos[self.index.ee]

    @property
    def surface_shift(self) -> float:
        """How far switches moved the surface plane along its normal, delta_0 [m]."""
        return float(self._surface[2])

    @property
    def surface_params(self) -> SurfaceParams:
        """The surface in effect."""
        return self.surface.params[self._i_surface]

    def set_surface(self, params: SurfaceParams) -> None:
        """Render ``params`` from now on, replacing the rest of the schedule."""
        times = [t for t in self.surface.times if t <= self.t]
        kept = list(self.surface.params[:len(times)])
        if times and abs(times[-1] - self.t) <= 1e-12:
            kept[-1] = params
        else:
            times.append(self.t)
            kept.append(params)
        self.surface = SurfaceSchedule(tuple(times), tuple(kept))
        self._select_surface(force=True)
        self._evaluate()

    def _select_surface(self, force: bool = False) -> None:
        # A switch within a small fraction of a step counts as reached (as the one-joint plant).
        i = self.surface.index_at(self.t + 1e-6 * self.h)
        if i == self._i_surface and not force:
            return
        p = self.surface.params[i]
        s = self._surface
        if self._i_surface < 0:  # reset: the plane where the file and parameters put it
            s[2] = 0.0
        else:
            # The new surface takes over the spring force of the old one where the tool is: a
            # massless surface would otherwise change its force at once by the stiffness ratio
            # (25 times on the soft-to-stiff switch), a blow no real surface change gives.
            delta = self.data.actuator_length[self.index.contact] - s[2]
            if delta < 0.0 and p.k_e > 0.0:
                s[2] += delta * (1.0 - s[0] / p.k_e)
        s[0], s[1] = p.k_e, p.d_e
        self._i_surface = i
        # The step count at which the next switch is due (checked by advance).
        later = self.surface.times[i + 1:]
        self._next_switch = (math.ceil(later[0] / self.h - 1e-6) if later else math.inf)

    # -- stepping -----------------------------------------------------------------------------
    def advance(self, n_steps: int) -> None:
        """Apply :attr:`tau_m` (clamped to +-tau_max) for ``n_steps`` RK4 steps of h."""
        if self._steps >= self._next_switch:
            self._select_surface()
        kernels.tick(*self._tick_args, n_steps, self._scratch, self._out, self.contact)
        self._steps += n_steps
        self.data.time = self._steps * self.h  # counted in steps: no rounding drift

    def advance_pieces(self, n_steps: int, starts: np.ndarray, taus: np.ndarray,
                       n_pieces: int, n_on: np.ndarray, truth: np.ndarray,
                       mean: np.ndarray) -> None:
        """Advance n_steps RK4 steps of h with the commands in pieces (a real-time period).

        Piece i of ``n_pieces`` holds the commands ``taus[i]`` [N m] from step ``starts[i]``
        (starts[0] = 0) on; joint j gets torque for its first ``n_on[j]`` steps, then 0 N m;
        every command is clamped to +-tau_max. ``truth`` (4, n) receives the state at the
        start (rows ``kernels.T_*``), ``mean`` the torque applied over the period
        (:func:`~mrfob_sim.core.arm.kernels.tick_pieces`). With one piece on for the whole
        period this is :meth:`advance` with ``tau_m = taus[0]``, bit for bit.
        """
        if self._steps >= self._next_switch:
            self._select_surface()
        kernels.tick_pieces(*self._pieces_args, n_steps, starts, taus, n_pieces, n_on,
                            self._scratch, self._out, self.contact, truth, mean, self._first)
        self._steps += n_steps
        self.data.time = self._steps * self.h

    def _evaluate(self) -> None:
        kernels.evaluate(*self._evaluate_args)

    @property
    def applied(self) -> np.ndarray:
        """The torque applied over the last ``advance`` (tau_m clamped) [N m] (a view)."""
        return self._applied
