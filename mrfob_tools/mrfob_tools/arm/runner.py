"""Offline closed loop of the arm: plant, outer loop and the per-joint controllers, tick by tick.

Per tick k (t_k = k T): the outer loop turns the plant's q_k, q_dot_k and F_d(t_k) into
tau_ref,k (:class:`~mrfob_sim.core.arm.outer_loop.OuterLoop`, its own model instance); the
six joint controllers run in one kernel call (:class:`~mrfob_control.core.joints.
JointControllers`, the kernel the controller node runs) on tau_ref, tau_s, theta and
theta_dot; the plant holds tau_m over [t_k, t_k + T) (``ArmJoints.step``, the call the arm
node's lockstep driver makes). E_MR-FOB (eq. 20) accumulates tau_frc_hat,k (theta_k+1 -
theta_k) per joint, as the one-joint runner does; E_frc (eq. 19) comes from the plant's RK4
state, tau_frc (the truth) at t_k with the torque of period k, as the node's
``sim_ground_truth``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from mrfob_control.core.compensation import I_TAU_E, I_TAU_REF, I_THETA, I_THETA_DOT, I_VALID
from mrfob_control.core.joints import JointControllers
from mrfob_sim.core.arm import ArmJoints, ArmPlant
from mrfob_sim.core.arm.joints import T_TAU_FRC
from mrfob_sim.core.arm.outer_loop import OuterLoop
from mrfob_tools.arm.protocol import ArmController, ArmProtocol, force_profile, \
    surface_schedule

__all__ = ['ArmRun', 'run_arm']

# Per-joint series recorded at every tick (shape (N, 6)).
JOINT_FIELDS = ('tau_ref', 'tau_s', 'tau_m', 'theta', 'theta_dot', 'q', 'q_dot', 'tau_frc',
                'tau_frc_hat', 'E_frc', 'E_MRFOB', 'E_port')


@dataclass(frozen=True)
class ArmRun:
    """Time series of one run at the controller ticks (SI units; per joint: (N, 6)).

    t [s]; f_d, F (the surface's force on the tool) [N]; delta (gap) [m]; E_env [J]; ee (N, 3)
    tool position [m]; per joint tau_ref, tau_s, tau_m (applied), tau_frc (truth),
    tau_frc_hat [N m], theta, q [rad], theta_dot, q_dot [rad/s], E_frc, E_MRFOB, E_port [J].
    tau_m[k] is the torque applied over [t_k, t_k + T), tau_frc[k] the friction at t_k with it.
    """

    label: str
    t: np.ndarray
    f_d: np.ndarray
    F: np.ndarray
    delta: np.ndarray
    E_env: np.ndarray
    ee: np.ndarray
    tau_ref: np.ndarray
    tau_s: np.ndarray
    tau_m: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    tau_frc: np.ndarray
    tau_frc_hat: np.ndarray
    E_frc: np.ndarray
    E_MRFOB: np.ndarray
    E_port: np.ndarray

    @property
    def eps_frc(self) -> np.ndarray:
        """eps_frc = E_frc - E_MR-FOB per joint [J] (>= 0: the observer took no energy)."""
        return self.E_frc - self.E_MRFOB

    @property
    def finite(self) -> bool:
        """Whether the run stayed finite (an unstable run is stopped at the first NaN/inf)."""
        return bool(np.all(np.isfinite(self.tau_s)))


def run_arm(protocol: ArmProtocol, controller: ArmController,
            duration: float | None = None) -> ArmRun:
    """Run ``controller`` through ``protocol`` from rest at the contact pose; return the series.

    ``duration`` [s] shortens the run (None: the protocol's). A run whose state leaves the
    finite numbers (an unstable loop) stops there; the rest of its series is NaN.
    """
    n_joints = protocol.arm.n
    if len(controller.joints) != n_joints:
        msg = f'controller {controller.label!r} has {len(controller.joints)} joint parameter ' \
              f'sets for {n_joints} joints'
        raise ValueError(msg)
    T = protocol.period
    n_sub = int(round(T / protocol.arm.h))
    if n_sub < 1 or not math.isclose(n_sub * protocol.arm.h, T, rel_tol=1e-9):
        msg = f'controller period {T} s is not a multiple of the arm RK4 step {protocol.arm.h} s'
        raise ValueError(msg)
    total = protocol.duration if duration is None else float(duration)
    n = int(round(total * protocol.rate_hz))
    t = np.arange(n) * T
    f_d = force_profile(protocol, t)
    plant = ArmPlant(protocol.arm, surface_schedule(protocol))
    joints = ArmJoints(plant)
    outer = OuterLoop(protocol.arm, protocol.hold, protocol.mass_scale)
    control = JointControllers(list(controller.joints))
    x = control.inputs
    x[:, I_VALID] = 1.0
    rec = {name: np.full((n, n_joints), np.nan) for name in JOINT_FIELDS}
    F = np.full(n, np.nan)
    delta = np.full(n, np.nan)
    E_env = np.full(n, np.nan)
    ee = np.full((n, 3), np.nan)
    e_mrfob = np.zeros(n_joints)
    theta_prev = np.empty(n_joints)
    hat = control.tau_frc_hat
    r_ref, r_s, r_m, r_th, r_thd = (rec[k] for k in ('tau_ref', 'tau_s', 'tau_m', 'theta',
                                                        'theta_dot'))
    r_q, r_qd, r_frc, r_hat, r_efrc, r_emr, r_port = (
        rec[k] for k in ('q', 'q_dot', 'tau_frc', 'tau_frc_hat', 'E_frc', 'E_MRFOB', 'E_port'))
    for k in range(n):
        outer.push(f_d[k])
        tau_ref = outer.update(plant.q, plant.q_dot)
        x[:, I_TAU_REF] = tau_ref
        x[:, I_TAU_E] = plant.tau_s
        x[:, I_THETA] = plant.theta
        x[:, I_THETA_DOT] = plant.theta_dot
        tau_m = control.step(T)
        # Record the state at t_k with the command computed from it.
        r_ref[k], r_s[k], r_th[k], r_thd[k] = tau_ref, plant.tau_s, plant.theta, plant.theta_dot
        r_q[k], r_qd[k], r_hat[k] = plant.q, plant.q_dot, hat
        r_efrc[k], r_emr[k], r_port[k] = plant.E_frc, e_mrfob, plant.E_port
        F[k], delta[k], E_env[k], ee[k] = plant.F, plant.contact[1], plant.E_env, \
            plant.ee_position
        theta_prev[:] = plant.theta
        joints.step(tau_m, n_sub)
        # The torque applied over [t_k, t_k + T), and the friction at t_k with it.
        r_m[k], r_frc[k] = joints.applied, joints.truth[T_TAU_FRC]
        e_mrfob += hat * (plant.theta - theta_prev)
        if not math.isfinite(plant.tau_s[0] + plant.tau_s[-1] + plant.F):
            break
    return ArmRun(controller.label, t, f_d, F, delta, E_env, ee, **rec)
