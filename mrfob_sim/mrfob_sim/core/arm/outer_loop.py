"""The outer loop: each joint's torque reference from a task-space force at the end effector.

    tau_ref = g_hat(q) + J_hat(q)^T W,
    W = [F_d + S (K_t (x_0 - x) - D_t x_dot);  K_r e_R - D_r omega]

g_hat is the gravity torque and J_hat = [J_p; J_r] the end effector's Jacobian (world frame,
link joints) of the loop's *own* MuJoCo model instance (:func:`~mrfob_sim.core.arm.model.
load_arm_model`, optionally with scaled link masses: a model error), never the plant's.
F_d [N] is the force the end effector is to apply to the surface (pushing in: along -n).

The hold terms keep the pose in the five directions the frictionless surface does not
constrain: the surface carries only a force along its normal n, so under g + J^T F_d alone
the arm is in neutral equilibrium along the surface and in orientation, and any torque error
(a mass error, friction the controller removes or leaves) makes it drift. S = I - n n^T takes
the normal out of the translational hold, so the hold never pushes against F_d; e_R is the
orientation error of the end effector's frame R to the held R_0,
e_R = (r_1 x r_01 + r_2 x r_02 + r_3 x r_03) / 2 (columns r_i), omega its angular velocity.
With all hold gains 0 the loop is exactly tau_ref = g_hat(q) + J_hat^T F_d.

An update is one jitted call (:func:`update_kernel`: MuJoCo's position and velocity stages and
``mj_jacSite`` called natively, :mod:`.native`, the products written out), the same code for
the offline runner and the outer loop node: a few microseconds where the same in Python
(numpy and six MuJoCo calls) took 46 us (``benchmarks/bench_arm.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
from numba import njit
import numpy as np

from mrfob_control.core.validation import quantity, validate_fields
from mrfob_sim.core.arm.model import ArmIndex, load_arm_model
from mrfob_sim.core.arm.native import (
    address,
    call_jac_site,
    call_model_data,
    F_JAC_SITE,
    F_POSITION,
    F_VELOCITY,
    FUNCTIONS,
)
from mrfob_sim.core.arm.params import ArmParams

__all__ = ['NO_HOLD', 'HoldGains', 'OuterLoop', 'normal_mass', 'update_kernel',
           'update_with_bindings']


@dataclass(frozen=True)
class HoldGains:
    """Gains of the pose hold in the directions the surface leaves free.

    The damping is small on purpose: the hold acts through the joints' force loops (about
    15 Hz), and its velocity feedback seen at the light wrist links is a stiff loop.
    D_t = 30 N s/m with D_r = 0.1 N m s/rad made a 30 Hz mode of the frictionless arm grow
    under PD at 2 kHz; these defaults leave it decaying (docs/arm.md, "The outer loop").
    """

    K_t: float = quantity(200.0, 'N/m', 'hold stiffness along the surface', ge=0.0)
    D_t: float = quantity(5.0, 'N s/m', 'hold damping along the surface', ge=0.0)
    K_r: float = quantity(1.0, 'N m/rad', 'hold stiffness of the tool orientation', ge=0.0)
    D_r: float = quantity(0.02, 'N m s/rad', 'hold damping of the tool orientation', ge=0.0)

    def __post_init__(self) -> None:
        """Validate: every gain finite and >= 0."""
        validate_fields(self)


NO_HOLD = HoldGains(0.0, 0.0, 0.0, 0.0)


def normal_mass(model: mujoco.MjModel, index: ArmIndex, q: np.ndarray, n: np.ndarray) -> float:
    """Return the link side's inertia seen along direction n at the site [kg].

    m_n = 1 / (n^T J_p M_q^-1 J_p^T n), M_q the links' mass matrix (rotors left out: behind
    their springs they do not move with a fast contact motion).
    """
    lnk = index.lnk
    d = mujoco.MjData(model)
    d.qpos[lnk] = q
    d.qpos[index.rot] = q
    mujoco.mj_forward(model, d)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, full, d.qM)
    M = full[np.ix_(lnk, lnk)]
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, d, jacp, None, index.ee)
    Jn = n @ jacp[:, lnk]
    return float(1.0 / (Jn @ np.linalg.solve(M, Jn)))


@njit(cache=True)
def update_kernel(fns, m_ptr, d_ptr, jacp_ptr, jacr_ptr, qpos, qvel, qfrc_bias, site_xpos,
                  site_xmat, jacp, jacr, lnk, rot, ee, q, q_dot, F_d, S, x_0, R_0, gains, g,
                  wrench, tau_ref):
    """tau_ref = g(q) + J_p^T w_t + J_r^T w_r at q [rad], q_dot [rad/s] (see the module doc).

    The MuJoCo arrays (qpos ... jacr) are views of the loop's own MjData and its Jacobian
    buffers, whose addresses are m_ptr, d_ptr, jacp_ptr, jacr_ptr; ``gains`` = [K_t, D_t, K_r,
    D_r]. Writes g (gravity torque), wrench = [w_t; w_r] and tau_ref, per link joint.
    """
    n = lnk.shape[0]
    for j in range(n):
        qpos[lnk[j]] = q[j]
        qpos[rot[j]] = q[j]
    for i in range(qvel.shape[0]):
        qvel[i] = 0.0
    # Positions, then the velocity-dependent forces at q_dot = 0: qfrc_bias = g(q).
    call_model_data(fns[F_POSITION], m_ptr, d_ptr)
    call_model_data(fns[F_VELOCITY], m_ptr, d_ptr)
    call_jac_site(fns[F_JAC_SITE], m_ptr, d_ptr, jacp_ptr, jacr_ptr, ee)
    K_t, D_t, K_r, D_r = gains[0], gains[1], gains[2], gains[3]
    for a in range(3):
        wrench[a] = F_d[a]
        wrench[3 + a] = 0.0
    if K_t != 0.0 or D_t != 0.0:
        # w_t += S (K_t (x_0 - x) - D_t J_p q_dot)
        pull = np.empty(3)
        for a in range(3):
            x_dot = 0.0
            for j in range(n):
                x_dot += jacp[a, lnk[j]] * q_dot[j]
            pull[a] = K_t * (x_0[a] - site_xpos[ee, a]) - D_t * x_dot
        for a in range(3):
            acc = 0.0
            for b in range(3):
                acc += S[a, b] * pull[b]
            wrench[a] += acc
    if K_r != 0.0 or D_r != 0.0:
        # e_R = (r_1 x r_01 + r_2 x r_02 + r_3 x r_03) / 2, r_i the columns of R (row-major
        # site_xmat), r_0i those of R_0; w_r = K_r e_R - D_r J_r q_dot.
        R = site_xmat[ee]
        for a in range(3):
            b, c = (a + 1) % 3, (a + 2) % 3
            e = 0.0
            for i in range(3):
                e += R[3 * b + i] * R_0[c, i] - R[3 * c + i] * R_0[b, i]
            omega = 0.0
            for j in range(n):
                omega += jacr[a, lnk[j]] * q_dot[j]
            wrench[3 + a] = K_r * 0.5 * e - D_r * omega
    for j in range(n):
        g[j] = qfrc_bias[lnk[j]]
        acc = g[j]
        for a in range(3):
            acc += jacp[a, lnk[j]] * wrench[a] + jacr[a, lnk[j]] * wrench[3 + a]
        tau_ref[j] = acc


class OuterLoop:
    """tau_ref of every joint from q, q_dot and the force F_d (see the module docstring)."""

    def __init__(self, params: ArmParams | None = None, hold: HoldGains | None = None,
                 mass_scale: Sequence[float] | None = None) -> None:
        """Build the loop's own model; hold the contact pose's end-effector frame."""
        self.params = ArmParams() if params is None else params
        self.hold = HoldGains() if hold is None else hold
        self.model, self.index = load_arm_model(self.params, mass_scale)
        self.data = mujoco.MjData(self.model)
        nv = self.model.nv
        self._jacp = np.zeros((3, nv))
        self._jacr = np.zeros((3, nv))
        self._lnk = self.index.lnk
        self._rot = self.index.rot
        # The surface normal n and the held pose, both from this model (its own estimate).
        self.normal = self._site_normal()
        self._S = np.eye(3) - np.outer(self.normal, self.normal)
        self._kinematics(np.asarray(self.params.contact_pose, dtype=float))
        self.x_0 = self.data.site_xpos[self.index.ee].copy()
        self.R_0 = self.data.site_xmat[self.index.ee].reshape(3, 3).copy()
        # Input written in place: the force [N] the end effector applies (world frame).
        self.F_d = np.zeros(3)
        self.tau_ref = np.zeros(len(self._lnk))
        # Parts of the last update (for logs): gravity torque and hold wrench.
        self.g = np.zeros(len(self._lnk))
        self.wrench = np.zeros(6)
        self._gains = np.zeros(4)
        self.set_hold(self.hold)
        d = self.data
        self._args = (FUNCTIONS, address(self.model), address(d), self._jacp.ctypes.data,
                      self._jacr.ctypes.data, d.qpos, d.qvel, d.qfrc_bias, d.site_xpos,
                      d.site_xmat, self._jacp, self._jacr, np.ascontiguousarray(self._lnk),
                      np.ascontiguousarray(self._rot), int(self.index.ee))
        self._rest = (self.F_d, self._S, self.x_0, self.R_0, self._gains, self.g, self.wrench,
                      self.tau_ref)
        # Compile (or load from numba's cache) now, not in a first real-time update.
        self.update(np.asarray(self.params.contact_pose, dtype=float), np.zeros(len(self._lnk)))

    def _site_normal(self) -> np.ndarray:
        d = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, d)
        return d.site_xmat[self.index.surface].reshape(3, 3)[:, 2].copy()

    def _kinematics(self, q: np.ndarray) -> None:
        d = self.data
        d.qpos[self._lnk] = q
        d.qpos[self._rot] = q
        d.qvel[:] = 0.0
        # Positions, then velocity-dependent forces at q_dot = 0: qfrc_bias = g(q).
        mujoco.mj_fwdPosition(self.model, d)
        mujoco.mj_fwdVelocity(self.model, d)

    def push(self, f: float) -> None:
        """Set F_d to a push of f [N] into the surface (F_d = -f n)."""
        np.multiply(self.normal, -float(f), out=self.F_d)

    def set_hold(self, hold: HoldGains) -> None:
        """Use the hold gains ``hold`` from the next update on (a live change)."""
        self.hold = hold
        self._gains[:] = (hold.K_t, hold.D_t, hold.K_r, hold.D_r)

    def update(self, q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
        """Return tau_ref [N m] per joint (a view, valid until the next call)."""
        update_kernel(*self._args, q, q_dot, *self._rest)
        return self.tau_ref


def update_with_bindings(loop: OuterLoop, q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
    """Return tau_ref by the loop's law in numpy and MuJoCo's Python bindings.

    The same law as :meth:`OuterLoop.update`, computed independently of its jitted kernel:
    the oracle the kernel is checked against (tests/sim/test_arm_outer_loop.py) and the cost
    it saves (benchmarks/bench_arm.py). Writes ``loop.data``.
    """
    m, d, ee, lnk = loop.model, loop.data, loop.index.ee, loop.index.lnk
    d.qpos[lnk] = q
    d.qpos[loop.index.rot] = q
    d.qvel[:] = 0.0
    mujoco.mj_fwdPosition(m, d)
    mujoco.mj_fwdVelocity(m, d)
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, jacr, ee)
    Jp, Jr = jacp[:, lnk], jacr[:, lnk]
    h = loop.hold
    S = np.eye(3) - np.outer(loop.normal, loop.normal)
    w_t = loop.F_d + S @ (h.K_t * (loop.x_0 - d.site_xpos[ee]) - h.D_t * (Jp @ q_dot))
    R = d.site_xmat[ee].reshape(3, 3)
    w_r = h.K_r * 0.5 * np.cross(R.T, loop.R_0.T).sum(axis=0) - h.D_r * (Jr @ q_dot)
    return d.qfrc_bias[lnk] + Jp.T @ w_t + Jr.T @ w_r
