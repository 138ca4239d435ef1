"""The arm's outer loop tau_ref = g(q) + J^T F_d: statics against MuJoCo and finite differences."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mrfob_control.core.compensation import (
    ControllerParams,
    I_TAU_E,
    I_TAU_REF,
    I_THETA,
    I_THETA_DOT,
    I_VALID,
)
from mrfob_control.core.friction import NoFriction
from mrfob_control.core.joints import JointControllers
from mrfob_sim.core.arm import ArmParams, ArmPlant, critical_damping, SurfaceParams, \
    SurfaceSchedule
from mrfob_sim.core.arm.outer_loop import HoldGains, NO_HOLD, normal_mass, OuterLoop, \
    update_with_bindings

FRICTIONLESS = ArmParams(frictions=(NoFriction(),) * 6)


def test_j_transpose_f_d_gives_f_d_at_a_rigid_contact_within_one_percent():
    """PD per joint, no friction, a rigid surface (1e6 N/m): the settled force is F_d +- 1 %.

    The contact force comes from the plant's surface (MuJoCo's kinematics and actuator
    transmission), the torques from the loop's own model instance: statics has to close.
    """
    outer = OuterLoop(FRICTIONLESS, NO_HOLD)
    m_n = normal_mass(outer.model, outer.index, np.asarray(FRICTIONLESS.contact_pose),
                      outer.normal)
    rigid = SurfaceParams(k_e=1e6, d_e=critical_damping(1e6, m_n))
    plant = ArmPlant(FRICTIONLESS, SurfaceSchedule.constant(rigid))
    control = JointControllers([ControllerParams(compensation='none')] * 6)
    x = control.inputs
    x[:, I_VALID] = 1.0
    T = 5e-4
    for f_d in (4.0, 12.0):
        outer.push(f_d)
        for _ in range(3000):  # 1.5 s
            x[:, I_TAU_REF] = outer.update(plant.q, plant.q_dot)
            x[:, I_TAU_E], x[:, I_THETA], x[:, I_THETA_DOT] = plant.tau_s, plant.theta, \
                plant.theta_dot
            plant.tau_m[:] = control.step(T)
            plant.advance(2)
        assert plant.F == pytest.approx(f_d, rel=1e-2)
        assert plant.contact[1] == pytest.approx(-f_d / 1e6, rel=2e-2)  # rigid: microns


def test_jacobian_torques_equal_virtual_work_by_finite_differences():
    """tau_i = F . dx/dq_i: the loop's J^T F against central differences of the tool position."""
    outer = OuterLoop(FRICTIONLESS, NO_HOLD)
    q = np.asarray(FRICTIONLESS.contact_pose) + np.array([0.05, -0.1, 0.08, 0.2, -0.1, 0.3])
    F = np.array([1.5, -4.0, 7.0])
    outer.F_d[:] = F
    tau = outer.update(q, np.zeros(6)) - outer.g
    m, idx = outer.model, outer.index
    d = mujoco.MjData(m)

    def tip(qq):
        d.qpos[idx.lnk] = d.qpos[idx.rot] = qq
        mujoco.mj_kinematics(m, d)
        return d.site_xpos[idx.ee].copy()

    eps = 1e-6
    expected = np.array([F @ (tip(q + eps * e) - tip(q - eps * e)) / (2 * eps)
                         for e in np.eye(6)])
    np.testing.assert_allclose(tau, expected, rtol=1e-7, atol=1e-8)


def test_without_hold_the_loop_is_gravity_plus_j_transpose_f_and_the_hold_restores_the_pose():
    """NO_HOLD: tau_ref - g = J^T F_d exactly; with the hold, a tangential offset is pushed back.

    The hold's force is orthogonal to the surface normal (it never fights F_d).
    """
    free = OuterLoop(FRICTIONLESS, NO_HOLD)
    held = OuterLoop(FRICTIONLESS, HoldGains())
    q = np.asarray(FRICTIONLESS.contact_pose)
    for loop in (free, held):
        loop.push(10.0)
        loop.update(q, np.zeros(6))
    np.testing.assert_allclose(held.tau_ref, free.tau_ref, atol=1e-12)  # at the held pose
    np.testing.assert_allclose(free.wrench[:3], -10.0 * free.normal, atol=1e-12)
    dq = np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0])  # base yaw: the tool slides sideways
    held.update(q + dq, np.zeros(6))
    hold_force = held.wrench[:3] + 10.0 * held.normal
    displacement = held.data.site_xpos[held.index.ee] - held.x_0
    assert hold_force @ held.normal == pytest.approx(0.0, abs=1e-12)
    tangential = displacement - (displacement @ held.normal) * held.normal
    assert hold_force @ tangential < -0.9 * HoldGains().K_t * (tangential @ tangential)


def test_the_surface_is_tilted_about_x_through_the_tool_at_the_contact_pose():
    """The loop's normal is (0, -sin a, cos a); the plane passes through the tool at q_c."""
    params = ArmParams(surface_tilt=0.3)
    loop = OuterLoop(params, NO_HOLD)
    np.testing.assert_allclose(loop.normal, [0.0, -np.sin(0.3), np.cos(0.3)], atol=1e-15)
    plant = ArmPlant(params, SurfaceSchedule.constant(SurfaceParams(k_e=0.0)))
    assert plant.contact[1] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(plant.ee_position, loop.x_0, atol=1e-12)
    push = OuterLoop(FRICTIONLESS, NO_HOLD)
    push.push(10.0)
    tau = push.update(np.asarray(FRICTIONLESS.contact_pose), np.zeros(6)) - push.g
    assert np.min(np.abs(tau)) > 0.25  # every joint carries part of a 10 N push


def test_mass_errors_scale_the_gravity_estimate():
    """Link masses scaled by 1.2 in the loop's own model: g_hat is 1.2 g (rotor tokens aside)."""
    q = np.asarray(FRICTIONLESS.contact_pose)
    nominal = OuterLoop(FRICTIONLESS, NO_HOLD)
    heavy = OuterLoop(FRICTIONLESS, NO_HOLD, mass_scale=[1.2] * 6)
    nominal.update(q, np.zeros(6))
    heavy.update(q, np.zeros(6))
    np.testing.assert_allclose(heavy.g, 1.2 * nominal.g, rtol=2e-3, atol=1e-4)
    assert not np.allclose(heavy.g, nominal.g)
    with pytest.raises(ValueError, match='mass_scale needs 6 finite factors > 0'):
        OuterLoop(FRICTIONLESS, NO_HOLD, mass_scale=[1.0] * 5)


def test_the_jitted_update_equals_the_law_written_with_numpy():
    """At random poses and rates, with every hold term on, the kernel equals numpy to 1e-12."""
    loop = OuterLoop(ArmParams(), HoldGains(K_t=300.0, D_t=7.0, K_r=2.0, D_r=0.05))
    rng = np.random.default_rng(26)
    for _ in range(20):
        q = np.asarray(loop.params.contact_pose) + rng.normal(0.0, 0.3, 6)
        q_dot = rng.normal(0.0, 1.0, 6)
        loop.push(rng.uniform(0.0, 15.0))
        tau = loop.update(q, q_dot).copy()
        np.testing.assert_allclose(tau, update_with_bindings(loop, q, q_dot), rtol=0, atol=1e-12)
    loop.set_hold(NO_HOLD)  # a live change: the next update has no hold terms
    tau = loop.update(q, q_dot).copy()
    np.testing.assert_allclose(tau, update_with_bindings(loop, q, q_dot), rtol=0, atol=1e-12)
    np.testing.assert_allclose(tau, loop.g + loop._jacp[:, loop.index.lnk].T @ loop.F_d,
                               rtol=0, atol=1e-12)
