"""Jitted RK4 of the six-joint SEA arm: MuJoCo's dynamics, the project's friction and contact.

State (all in MuJoCo's ``MjData`` or the plant's arrays, SI units):
qpos = [theta_1, q_1, ..., theta_6, q_6] [rad], qvel the rates [rad/s], and per joint the
friction model's internal state z [rad] (LuGre bristles), the energy dissipated by friction
E_frc [J] (eq. 19) and the energy the joint's spring delivered to the link side
E_port = int tau_s q_dot dt [J]; E_env [J], the energy that went into the surface.

One evaluation of the rates (a stage) is MuJoCo's forward dynamics split at its stages:

1. ``mj_fwdPosition``: kinematics, mass matrix, tendon lengths (the springs theta - q) and the
   contact actuator's length, the signed gap delta of the end effector to the surface along
   its normal (> 0: apart);
2. ``mj_fwdVelocity``: bias forces, the springs' passive torques (tau_s = k (theta - q) on the
   link, -tau_s on the rotor) and the gap rate delta_dot;
3. the project's laws: the surface force F = max(0, -k_e delta - d_e delta_dot) for delta < 0
   and 0 otherwise, a penalty contact (the paper's environment E(s) = d_e s + k_e made
   unilateral, without a pre-contact pull or a sticky release; ``surface`` = [k_e, d_e,
   delta_0], delta = actuator length - delta_0, the gap to the plane's current place, see
   :class:`~mrfob_sim.core.arm.plant.ArmPlant`); the friction torque of each
   rotor by :func:`mrfob_control.core.friction.friction_torque`, the kernel of the one-joint
   simulator, with the applied torque tau_app = tau_m - tau_s its stick term needs; the rotor
   gets tau_m - tau_frc as a generalised force (``qfrc_applied``);
4. ``mj_fwdActuation`` maps F onto the joints through the actuator's moment (J^T n);
   ``mj_fwdAcceleration`` solves M qacc = qfrc_smooth (no constraints: MuJoCo's contact is off).

Friction and contact thus enter every RK4 stage, as in the one-joint simulator
(:mod:`mrfob_sim.core.integrator`): MuJoCo's own RK4 would hold qfrc_applied over the step,
a first-order treatment of the friction (the bench ``benchmarks/bench_arm.py`` compares both).
The classical RK4 is written out here because its stages must run this sequence; all joints
are hinges, so qpos_dot = qvel entry for entry.
"""

from __future__ import annotations

import math

from numba import njit

from mrfob_control.core.friction import friction_state_derivative, friction_torque
from mrfob_sim.core.arm.native import (
    call_model_data,
    F_ACCELERATION,
    F_ACTUATION,
    F_POSITION,
    F_VELOCITY,
)

__all__ = ['N_EXTRA', 'N_OUT', 'advance', 'contact_force', 'evaluate', 'tick', 'tick_pieces']

# Layout of the extra RK4 state ``w`` next to qpos/qvel: per joint z, E_frc, E_port, then
# E_env. Its length is 3 n + 1 for n joints.
N_EXTRA = 3


@njit(cache=True)
def contact_force(delta, delta_dot, k_e, d_e):
    """Return the surface force F [N] >= 0 on the end effector along the normal.

    delta [m] is the signed gap (< 0: penetration), delta_dot [m/s] its rate, k_e [N/m] and
    d_e [N s/m] the surface's stiffness and damping: F = max(0, -k_e delta - d_e delta_dot)
    in contact (delta < 0), 0 apart.
    """
    if delta >= 0.0:
        return 0.0
    f = -k_e * delta - d_e * delta_dot
    return f if f > 0.0 else 0.0


@njit(cache=True)
def _contact(fns, m_ptr, d_ptr, ctrl, act_length, act_velocity, surface):
    """Run MuJoCo's position and velocity stages (steps 1, 2 above), then the contact law.

    Writes the surface force into ``ctrl`` (the contact actuator; step 4 maps it onto the
    joints) and returns (F [N], delta [m], delta_dot [m/s]): what :func:`_rates` and
    :func:`evaluate` both need of a state.
    """
    call_model_data(fns[F_POSITION], m_ptr, d_ptr)
    call_model_data(fns[F_VELOCITY], m_ptr, d_ptr)
    delta = act_length[0] - surface[2]
    delta_dot = act_velocity[0]
    f_c = contact_force(delta, delta_dot, surface[0], surface[1])
    ctrl[0] = f_c
    return f_c, delta, delta_dot


@njit(cache=True)
def _rates(fns, m_ptr, d_ptr, qpos, qvel, qfrc_applied, qfrc_passive, ctrl, act_length,
           act_velocity, qacc_smooth, rot, lnk, tau_m, codes, frp, surface, w, dq, dv, dw):
    """Evaluate the rates at the state in qpos, qvel (already written) and w.

    dq, dv receive qpos_dot and qvel_dot, dw the rates of w. Returns nothing.
    """
    n = rot.shape[0]
    f_c, _, delta_dot = _contact(fns, m_ptr, d_ptr, ctrl, act_length, act_velocity, surface)
    for j in range(n):
        r = rot[j]
        tau_s = qfrc_passive[lnk[j]]
        v = qvel[r]
        z = w[j]
        tau_frc = friction_torque(codes[j], frp[j], v, z, tau_m[j] - tau_s)
        qfrc_applied[r] = tau_m[j] - tau_frc
        dw[j] = friction_state_derivative(codes[j], frp[j], v, z)
        dw[n + j] = v * tau_frc
        dw[2 * n + j] = tau_s * qvel[lnk[j]]
    dw[3 * n] = -f_c * delta_dot
    call_model_data(fns[F_ACTUATION], m_ptr, d_ptr)
    call_model_data(fns[F_ACCELERATION], m_ptr, d_ptr)
    for i in range(qvel.shape[0]):
        dq[i] = qvel[i]
        dv[i] = qacc_smooth[i]


@njit(cache=True)
def advance(fns, m_ptr, d_ptr, qpos, qvel, qfrc_applied, qfrc_passive, ctrl, act_length,
            act_velocity, qacc_smooth, rot, lnk, tau_m, codes, frp, surface, w, h, n_steps,
            scratch):
    """Advance the arm by n_steps classical RK4 steps of h [s] with tau_m [N m] held (ZOH).

    fns: the MuJoCo stage functions (:data:`~mrfob_sim.core.arm.native.FUNCTIONS`); m_ptr,
    d_ptr: the model's and data's addresses; the arrays after them are views of that data.

    qpos, qvel, w are updated in place (the caller keeps MjData.time). ``scratch`` is a
    (15, max(nv, len(w))) work array (no allocation per call).
    tau_m must already be clamped to the motor limits.
    """
    nv = qvel.shape[0]
    nw = w.shape[0]
    q0 = scratch[0]
    v0 = scratch[1]
    w0 = scratch[2]
    kq = scratch[3:7]
    kv = scratch[7:11]
    kw = scratch[11:15]
    for _ in range(n_steps):
        for i in range(nv):
            q0[i] = qpos[i]
            v0[i] = qvel[i]
        for i in range(nw):
            w0[i] = w[i]
        for s in range(4):
            if s > 0:
                c = h if s == 3 else 0.5 * h
                for i in range(nv):
                    qpos[i] = q0[i] + c * kq[s - 1, i]
                    qvel[i] = v0[i] + c * kv[s - 1, i]
                for i in range(nw):
                    w[i] = w0[i] + c * kw[s - 1, i]
            _rates(fns, m_ptr, d_ptr, qpos, qvel, qfrc_applied, qfrc_passive, ctrl, act_length,
                   act_velocity, qacc_smooth, rot, lnk, tau_m, codes, frp, surface, w, kq[s],
                   kv[s], kw[s])
        b = h / 6.0
        for i in range(nv):
            qpos[i] = q0[i] + b * (kq[0, i] + 2.0 * kq[1, i] + 2.0 * kq[2, i] + kq[3, i])
            qvel[i] = v0[i] + b * (kv[0, i] + 2.0 * kv[1, i] + 2.0 * kv[2, i] + kv[3, i])
        for i in range(nw):
            w[i] = w0[i] + b * (kw[0, i] + 2.0 * kw[1, i] + 2.0 * kw[2, i] + kw[3, i])


# Rows of the output array of :func:`evaluate` and :func:`tick` (one column per joint).
O_THETA, O_THETA_DOT, O_Q, O_Q_DOT, O_TAU_S, O_TAU_FRC = range(6)
N_OUT = 6


@njit(cache=True)
def evaluate(fns, m_ptr, d_ptr, qpos, qvel, qfrc_passive, ctrl, act_length, act_velocity, rot,
             lnk, tau_m, codes, frp, surface, w, out, contact):
    """Fill the outputs at the current state: MuJoCo's position and velocity stages only.

    ``out`` rows (``O_*``): theta, theta_dot, q, q_dot, tau_s (MuJoCo's spring torque on each
    link), tau_frc (the friction at this state for the held tau_m), one column per joint;
    ``contact`` = [F [N], delta [m], delta_dot [m/s]].
    """
    contact[0], contact[1], contact[2] = _contact(fns, m_ptr, d_ptr, ctrl, act_length,
                                                  act_velocity, surface)
    for j in range(rot.shape[0]):
        r = rot[j]
        tau_s = qfrc_passive[lnk[j]]
        out[O_THETA, j] = qpos[r]
        out[O_THETA_DOT, j] = qvel[r]
        out[O_Q, j] = qpos[lnk[j]]
        out[O_Q_DOT, j] = qvel[lnk[j]]
        out[O_TAU_S, j] = tau_s
        out[O_TAU_FRC, j] = friction_torque(codes[j], frp[j], qvel[r], w[j], tau_m[j] - tau_s)


@njit(cache=True)
def tick(fns, m_ptr, d_ptr, qpos, qvel, qfrc_applied, qfrc_passive, ctrl, act_length,
         act_velocity, qacc_smooth, rot, lnk, tau_cmd, tau_max, applied, codes, frp, surface,
         w, h, n_steps, scratch, out, contact):
    """One call per controller tick: clamp, advance, evaluate.

    applied = clip(tau_cmd, -tau_max, tau_max) [N m]; :func:`advance` by n_steps RK4 steps
    of h [s] with it held; :func:`evaluate` into ``out`` and ``contact``. One call instead
    of three: numba's dispatch costs about 3 us per call of this many arguments.
    """
    for j in range(rot.shape[0]):
        t = tau_cmd[j]
        m = tau_max[j]
        applied[j] = m if t > m else (-m if t < -m else t)
    if n_steps > 0:
        advance(fns, m_ptr, d_ptr, qpos, qvel, qfrc_applied, qfrc_passive, ctrl, act_length,
                act_velocity, qacc_smooth, rot, lnk, applied, codes, frp, surface, w, h,
                n_steps, scratch)
    evaluate(fns, m_ptr, d_ptr, qpos, qvel, qfrc_passive, ctrl, act_length, act_velocity, rot,
             lnk, applied, codes, frp, surface, w, out, contact)


# Columns of the truth rows of :func:`tick_pieces` (at the start of the period), as the
# one-joint plant's (:mod:`mrfob_sim.core.joints`): tau_frc [N m], z [rad], E_frc [J], tau_s
# [N m].
T_TAU_FRC, T_Z, T_E_FRC, T_TAU_S = 0, 1, 2, 3


@njit(cache=True)
def tick_pieces(fns, m_ptr, d_ptr, qpos, qvel, qfrc_applied, qfrc_passive, ctrl, act_length,
                act_velocity, qacc_smooth, rot, lnk, tau_max, applied, codes, frp, surface, w,
                h, n_steps, starts, taus, n_pieces, n_on, scratch, out, contact, truth, mean,
                first):
    """One real-time period of n_steps RK4 steps in pieces of constant torque: one call.

    Piece i starts at step ``starts[i]`` (starts[0] = 0) with the commands ``taus[i, j]``
    [N m]; joint j has torque for its first ``n_on[j]`` steps and 0 N m after (a cut); each
    command is clamped to +-tau_max. ``truth[:, j]`` gets the state at the period's start
    (rows ``T_*``: the friction for the first step's torque, z, E_frc, tau_s, read from the
    last :func:`evaluate`), ``mean[j]`` the mean torque applied over the period, ``applied``
    the last step's; then :func:`evaluate`. With one piece and every ``n_on = n_steps`` the
    state is :func:`tick`'s bit for bit (the same steps in the same order), and ``mean`` the
    clamped command exactly. ``first`` (n,) is work space.
    """
    n = rot.shape[0]
    for j in range(n):
        t = taus[0, j] if n_on[j] > 0 else 0.0
        m = tau_max[j]
        t = m if t > m else (-m if t < -m else t)
        tau_s = out[O_TAU_S, j]
        truth[T_TAU_FRC, j] = friction_torque(codes[j], frp[j], out[O_THETA_DOT, j], w[j],
                                              t - tau_s)
        truth[T_Z, j] = w[j]
        truth[T_E_FRC, j] = w[n + j]
        truth[T_TAU_S, j] = tau_s
        mean[j] = 0.0
        first[j] = t
    i = 0
    for s in range(n_steps):
        while i + 1 < n_pieces and starts[i + 1] <= s:
            i += 1
        for j in range(n):
            t = taus[i, j] if s < n_on[j] else 0.0
            m = tau_max[j]
            t = m if t > m else (-m if t < -m else t)
            applied[j] = t
            mean[j] += t
            if t != first[j]:
                first[j] = math.nan  # the torque changed within the period
        advance(fns, m_ptr, d_ptr, qpos, qvel, qfrc_applied, qfrc_passive, ctrl, act_length,
                act_velocity, qacc_smooth, rot, lnk, applied, codes, frp, surface, w, h, 1,
                scratch)
    for j in range(n):
        if n_steps == 0:
            mean[j] = 0.0
        elif math.isnan(first[j]):
            mean[j] = mean[j] / n_steps
        else:  # constant: the mean is that torque, exactly
            mean[j] = first[j]
    evaluate(fns, m_ptr, d_ptr, qpos, qvel, qfrc_passive, ctrl, act_length, act_velocity, rot,
             lnk, applied, codes, frp, surface, w, out, contact)
