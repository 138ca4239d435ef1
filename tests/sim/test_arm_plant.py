"""The SEA arm plant against independent computations (MuJoCo's own functions, closed forms)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mrfob_control.core.friction import NoFriction, StribeckFriction
from mrfob_sim.core.arm import (
    ArmParams,
    ArmPlant,
    static_rotor_angles,
    SurfaceParams,
    SurfaceSchedule,
)
from mrfob_sim.core.arm.kernels import contact_force

FRICTIONLESS = ArmParams(frictions=(NoFriction(),) * 6)
AWAY = SurfaceSchedule.constant(SurfaceParams(k_e=0.0))  # no surface force anywhere


def _energy(plant: ArmPlant) -> float:
    """Total energy [J] from the state alone: v^T M v / 2 + sum m g z_com + sum k d^2 / 2."""
    m, d, idx = plant.model, plant.data, plant.index
    probe = mujoco.MjData(m)
    probe.qpos[:] = d.qpos
    probe.qvel[:] = d.qvel
    mujoco.mj_forward(m, probe)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, M, probe.qM)
    kinetic = 0.5 * probe.qvel @ M @ probe.qvel
    gravity = float(np.sum(m.body_mass * -(probe.xipos @ m.opt.gravity)))
    stretch = probe.qpos[idx.rot] - probe.qpos[idx.lnk]
    springs = 0.5 * float(np.sum(m.tendon_stiffness[idx.spring] * stretch ** 2))
    return kinetic + gravity + springs


def _swinging(params: ArmParams = FRICTIONLESS) -> ArmPlant:
    """Return the arm released away from the surface, every spring wound up by 0.2 rad."""
    plant = ArmPlant(params, AWAY)
    q0 = np.asarray(params.contact_pose) + np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.2])
    plant.reset(q=q0, theta=q0 + 0.2)
    return plant


def _push_torque(plant: ArmPlant) -> np.ndarray:
    """Joint torques [N m] of a 1 N push into the surface at the current pose, J_p^T (-n)."""
    m, d, idx = plant.model, plant.data, plant.index
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, None, idx.ee)
    n = d.site_xmat[idx.surface].reshape(3, 3)[:, 2]
    return -(jacp[:, idx.lnk].T @ n)


def test_tau_s_is_k_times_theta_minus_q_from_the_joint_positions():
    """The sensor tau_s (MuJoCo's spring tendon on each link) equals k (theta - q) from qpos."""
    plant = _swinging(ArmParams())
    plant.tau_m[:] = [1.0, -2.0, 0.5, 0.3, -0.2, 0.1]
    k = np.array([a.k for a in plant.params.actuators])
    worst = 0.0
    for _ in range(200):
        plant.advance(2)
        d = plant.data
        expected = k * (d.qpos[plant.index.rot] - d.qpos[plant.index.lnk])
        np.testing.assert_array_equal(plant.theta, d.qpos[plant.index.rot])
        np.testing.assert_array_equal(plant.q, d.qpos[plant.index.lnk])
        worst = max(worst, float(np.max(np.abs(plant.tau_s - expected))))
    assert worst <= 1e-12 * 58.0
    assert np.max(np.abs(plant.tau_s)) > 1.0  # the springs were loaded


def test_energy_drifts_at_most_a_thousandth_over_10_s_without_friction_or_input():
    """No friction, tau_m = 0, no contact: max |E(t) - E(0)| over 10 s <= 0.1 % of E(0).

    Gravity's potential is counted from the initial pose, so E(0) is the energy wound into
    the springs (6 x 58 x 0.2^2 / 2 = 6.96 J) and the bound is relative to the energy that
    moves. The energy is computed from the state (mass matrix, centres of mass, spring
    stretch), independently of the integrator; MuJoCo's own energy agrees.
    """
    plant = _swinging()
    gravity_0 = _energy(plant) - 0.5 * 58.0 * 0.2 ** 2 * 6
    e0 = _energy(plant) - gravity_0
    assert e0 == pytest.approx(6.96, rel=1e-12)
    worst, moved = 0.0, 0.0
    for _ in range(200):  # 200 x 50 ms = 10 s
        plant.advance(200)
        e = _energy(plant) - gravity_0
        worst = max(worst, abs(e - e0))
        moved = max(moved, float(np.max(np.abs(plant.q_dot))))
    assert plant.t == pytest.approx(10.0, abs=1e-12)
    assert moved > 1.0  # it did swing
    assert worst <= 1e-3 * e0
    # MuJoCo's energy (gravity, tendon springs, kinetic) is the same function of the state.
    m, d = plant.model, plant.data
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    mujoco.mj_forward(m, d)
    assert float(np.sum(d.energy)) == pytest.approx(_energy(plant), abs=1e-9)


def test_kernel_rk4_equals_mujocos_rk4_without_friction_and_contact():
    """With no friction and no surface force, the hand-written RK4 equals mujoco.mj_step RK4."""
    plant = _swinging()
    plant.tau_m[:] = [0.5, -1.0, 0.3, 0.1, 0.0, -0.1]
    m, d = plant.model, plant.data
    ref = mujoco.MjData(m)
    ref.qpos[:] = d.qpos
    ref.qvel[:] = d.qvel
    m.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    ref.qfrc_applied[plant.index.rot] = plant.tau_m
    for _ in range(100):
        plant.advance(2)
        mujoco.mj_step(m, ref, nstep=2)
    assert np.max(np.abs(d.qpos - ref.qpos)) <= 1e-10
    assert np.max(np.abs(d.qvel - ref.qvel)) <= 1e-8
    assert np.max(np.abs(d.qvel)) > 0.1


def test_static_pose_under_gravity_matches_mujocos_bias_forces():
    """At rest with tau_m = tau_s, the spring torques equal g(q) and the arm does not move.

    g(q) two ways: MuJoCo's bias force (recursive Newton-Euler) and sum_b J_com,b^T m_b g
    (each body's centre-of-mass Jacobian); they agree, tau_s equals them, and after 2 s the
    links have moved by less than 1e-9 rad (the sticking friction of Table I included).
    """
    plant = ArmPlant(ArmParams(), AWAY)
    m, idx = plant.model, plant.index
    d = mujoco.MjData(m)
    d.qpos[idx.lnk] = d.qpos[idx.rot] = plant.params.contact_pose
    mujoco.mj_forward(m, d)
    g = np.zeros(m.nv)
    jac = np.zeros((3, m.nv))
    for b in range(1, m.nbody):
        mujoco.mj_jacBodyCom(m, d, jac, None, b)
        g -= m.body_mass[b] * jac.T @ m.opt.gravity
    np.testing.assert_allclose(d.qfrc_bias, g, atol=1e-12)
    np.testing.assert_allclose(plant.tau_s, g[idx.lnk], atol=1e-12)
    assert np.max(np.abs(g[idx.lnk])) > 5.0
    q0 = plant.q.copy()
    plant.tau_m[:] = plant.tau_s
    for _ in range(4000):
        plant.advance(2)
    assert np.max(np.abs(plant.q - q0)) < 1e-9
    np.testing.assert_allclose(static_rotor_angles(m, idx, q0), plant.theta, atol=1e-9)


def test_contact_force_is_the_unilateral_penalty_law():
    """F = max(0, -k_e delta - d_e delta_dot) in contact, 0 apart, whatever the velocity."""
    assert contact_force(-1e-3, 0.0, 2000.0, 30.0) == pytest.approx(2.0)
    assert contact_force(-1e-3, -0.01, 2000.0, 30.0) == pytest.approx(2.3)
    assert contact_force(-1e-3, 0.1, 2000.0, 30.0) == 0.0  # leaving fast: no pull
    assert contact_force(1e-3, -1.0, 2000.0, 30.0) == 0.0  # approaching: no force yet
    assert contact_force(0.0, -1.0, 2000.0, 30.0) == 0.0


def test_gap_rate_is_the_normal_velocity_of_the_end_effector():
    """The contact's gap rate (MuJoCo's actuator velocity) equals n . J_p q_dot."""
    plant = _swinging()
    for _ in range(50):
        plant.advance(2)
    m, d, idx = plant.model, plant.data, plant.index
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, None, idx.ee)
    n = d.site_xmat[idx.surface].reshape(3, 3)[:, 2]
    assert plant.contact[2] == pytest.approx(n @ jacp @ d.qvel, rel=1e-12, abs=1e-15)
    gap = (d.site_xpos[idx.ee] - d.site_xpos[idx.surface]) @ n
    assert plant.contact[1] == pytest.approx(gap, abs=1e-12)
    assert abs(plant.contact[2]) > 1e-3


def test_pressing_on_the_surface_stores_k_e_delta_squared_over_two():
    """Pushed slowly into a surface without damping, E_env = k_e delta^2 / 2 and F = -k_e delta."""
    plant = ArmPlant(ArmParams(), SurfaceSchedule.constant(SurfaceParams(k_e=3000.0, d_e=0.0)))
    base, per_newton = plant.tau_s.copy(), _push_torque(plant)
    for i in range(4000):  # a slow ramp to a 6 N push
        plant.tau_m[:] = base + per_newton * 6.0 * min(1.0, i / 3000)
        plant.advance(2)
    delta = plant.contact[1]
    assert delta < -1e-4
    assert plant.F == pytest.approx(-3000.0 * delta, rel=1e-9)
    assert plant.E_env == pytest.approx(0.5 * 3000.0 * delta ** 2, rel=1e-9)


def test_a_soft_to_stiff_switch_keeps_the_force_continuous():
    """At the switch the spring force k_e (-delta) is the same just before and just after.

    The damping is the same on both surfaces here, so the whole force is.
    """
    schedule = SurfaceSchedule((0.0, 0.3), (SurfaceParams(2000.0, 50.0),
                                            SurfaceParams(50000.0, 50.0)))
    plant = ArmPlant(ArmParams(), schedule)
    plant.tau_m[:] = plant.tau_s + 5.0 * _push_torque(plant)
    before = gap = None
    while plant.t < 0.3 - 1e-9:
        plant.advance(2)
        before, gap = plant.F, plant.contact[1]
    plant.advance(0)  # selects the stiff surface at t = 0.3 s
    assert before > 1.0
    assert plant.F == pytest.approx(before, rel=1e-12)
    assert plant.contact[1] * 50000.0 == pytest.approx(gap * 2000.0, rel=1e-12)
    assert plant.surface_shift < 0.0


def test_stiction_holds_a_rotor_below_f_s_without_creep():
    """Table I friction (eq. 21 with the stick term): a load below f_s leaves theta fixed."""
    params = ArmParams(frictions=(StribeckFriction(),) * 6)
    plant = ArmPlant(params, AWAY)
    plant.tau_m[:] = plant.tau_s + 0.3  # 0.3 N m < f_s = 0.439 N m on every rotor
    th0 = plant.theta.copy()
    for _ in range(2000):
        plant.advance(2)
    assert np.max(np.abs(plant.theta - th0)) < 1e-6
    plant.tau_m[:] = plant.tau_s + 0.6  # above f_s: it slides
    for _ in range(200):
        plant.advance(2)
    assert np.min(np.abs(plant.theta - th0)) > 1e-3


def test_bad_parameters_are_refused_with_their_name():
    with pytest.raises(ValueError, match='actuators needs one entry per joint'):
        ArmParams(actuators=())
    with pytest.raises(ValueError, match='frictions entries must be friction models'):
        ArmParams(frictions=(1.0,) * 6)
    with pytest.raises(ValueError, match='contact_pose'):
        ArmParams(contact_pose=(0.0, 0.0, math.nan, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='h = 0'):
        ArmParams(h=0.0)
    with pytest.raises(ValueError, match='k_e'):
        SurfaceParams(k_e=-1.0)
    with pytest.raises(ValueError, match='increase strictly'):
        SurfaceSchedule((0.0, 0.0), (SurfaceParams(1.0), SurfaceParams(2.0)))


def test_the_drivers_interface_equals_advance_and_applies_pieces_and_cuts():
    """ArmJoints: a lockstep step is advance() bit for bit; real-time pieces and a cut as given.

    The pieces run against a plant stepped by hand, one RK4 step at a time with the torque of
    each step; the mean torque is the steps' mean; the truth is the state at the start.
    """
    from mrfob_sim.core.arm import ArmJoints
    from mrfob_control.core.friction import friction_torque
    from mrfob_sim.core.arm.joints import T_E_FRC, T_TAU_FRC, T_TAU_S, T_Z

    surface = SurfaceSchedule.constant(SurfaceParams(k_e=2000.0, d_e=31.6))
    by_hand, driven = ArmPlant(surface=surface), ArmPlant(surface=surface)
    joints = ArmJoints(driven)
    rng = np.random.default_rng(3)
    for _ in range(50):  # lockstep: one command held over the period
        cmd = rng.normal(0.0, 8.0, 6)
        cmd[0] = 45.0  # beyond tau_max = 30 N m: clamped alike
        by_hand.tau_m[:] = cmd
        by_hand.advance(2)
        joints.step(cmd, 2)
        assert np.array_equal(driven.q, by_hand.q) and np.array_equal(driven.theta_dot,
                                                                         by_hand.theta_dot)
        assert np.array_equal(joints.applied, by_hand.applied)
    # Real time, 4 steps: command a from step 0, b from step 1, c from step 3; joint 2 cut
    # after 2 steps, joint 5 after none.
    a, b, c = (rng.normal(0.0, 5.0, 6) for _ in range(3))
    starts = np.array([0, 1, 3], dtype=np.int64)
    taus = np.stack([a, b, c])
    n_on = np.array([4, 4, 2, 4, 4, 0], dtype=np.int64)
    per_step = np.stack([a, b, b, c])
    per_step[2:, 2] = 0.0
    per_step[:, 5] = 0.0
    start = (by_hand.tau_s.copy(), by_hand.z.copy(), by_hand.E_frc.copy())
    theta_dot0 = by_hand.theta_dot.copy()
    joints.advance(taus, starts, 3, 4, n_on)
    for torque in per_step:
        by_hand.tau_m[:] = torque
        by_hand.advance(1)
    assert np.array_equal(driven.q, by_hand.q) and np.array_equal(driven.tau_s, by_hand.tau_s)
    np.testing.assert_allclose(joints.applied, per_step.mean(axis=0), rtol=0, atol=1e-15)
    assert np.array_equal(joints.truth[T_TAU_S], start[0])
    assert np.array_equal(joints.truth[T_Z], start[1])
    assert np.array_equal(joints.truth[T_E_FRC], start[2])
    frc = [friction_torque(f.code, f.as_array(), theta_dot0[j], start[1][j],
                           per_step[0, j] - start[0][j])
           for j, f in enumerate(driven.params.frictions)]
    np.testing.assert_allclose(joints.truth[T_TAU_FRC], frc, rtol=0, atol=1e-12)
