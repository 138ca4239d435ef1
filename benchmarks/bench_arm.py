"""Cost per 2 kHz tick and energy drift of the arm plant's integrator candidates.

    scripts/in_env python benchmarks/bench_arm.py [--ticks N] [--repeat N] [--json PATH]

Candidates (all on the project's MJCF, six SEA joints, 12 degrees of freedom):

- ``kernel RK4``: :class:`mrfob_sim.core.arm.ArmPlant` (friction and contact in every RK4
  stage, one jitted call per tick), steps h = 1e-4, 2.5e-4, 5e-4 s (5, 2, 1 per tick);
- ``mj_step RK4`` / ``Euler`` / ``implicitfast``: MuJoCo's own integrators called from a
  jitted loop, the friction computed before each step and held over it (qfrc_applied);
- ``mj_step nstep``: ``mujoco.mj_step(m, d, nstep)`` from Python, friction held over the whole
  0.5 ms tick (what a plain Python node would do).

Columns: CPU time per tick [us] (process time, the least of ``--repeat`` measurements taken
in turn with the other candidates, the median beside it: the machine is shared), the
largest |E(t) - E(0)| over 10 s without friction or input relative to E(0)
(the springs wound up by 0.2 rad, as tests/sim/test_arm_plant.py; the test's bound is 0.1 %),
and the largest |tau_s - tau_s,ref| over 2 s of a stick-slip excitation with Table I friction
against the kernel at h = 2.5e-5 s. The CPU figure also lists what a node's tick adds: the
arm node's real-time period (two pieces of torque, one kernel call), the six joint controllers
(one kernel call) and the outer loop (one jitted call, and the same written with numpy and
MuJoCo's Python bindings, what it cost before). ``--json`` also writes the printed figures
(``benchmarks/report.py`` turns them into docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import ctypes
from dataclasses import replace
import json
import math
from pathlib import Path
import time

import mujoco
from numba import njit
import numpy as np

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.friction import friction_torque, NoFriction
from mrfob_control.core.joints import JointControllers
from mrfob_sim.core.arm import (
    ArmJoints,
    ArmParams,
    ArmPlant,
    static_rotor_angles,
    SurfaceParams,
    SurfaceSchedule,
)
from mrfob_sim.core.arm.native import address, call_model_data, LIBRARY
from mrfob_sim.core.arm.outer_loop import OuterLoop, update_with_bindings

T = 5e-4  # controller period [s]
AWAY = SurfaceSchedule.constant(SurfaceParams(k_e=0.0))
MJ_STEP = ctypes.cast(LIBRARY.mj_step, ctypes.c_void_p).value
OFFSET = np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.2])  # release pose relative to the contact pose


@njit(cache=True)
def _friction_into(qpos, qvel, qfrc_applied, qfrc_passive, rot, lnk, tau_m, codes, frp):
    for j in range(rot.shape[0]):
        tau_s = qfrc_passive[lnk[j]]
        qfrc_applied[rot[j]] = tau_m[j] - friction_torque(codes[j], frp[j], qvel[rot[j]], 0.0,
                                                          tau_m[j] - tau_s)


@njit(cache=True)
def _mj_advance(fn, m_ptr, d_ptr, qpos, qvel, qfrc_applied, qfrc_passive, rot, lnk, tau_m,
                codes, frp, n):
    for _ in range(n):
        _friction_into(qpos, qvel, qfrc_applied, qfrc_passive, rot, lnk, tau_m, codes, frp)
        call_model_data(fn, m_ptr, d_ptr)


class _MuJoCoStepper:
    """MuJoCo's own integrator on the plant's model; friction held over each step (or tick)."""

    def __init__(self, params: ArmParams, integrator: str, h: float, python: bool) -> None:
        self.plant = ArmPlant(params, AWAY)  # the model with the parameters written in
        self.m, self.d = self.plant.model, self.plant.data
        self.m.opt.integrator = int(getattr(mujoco.mjtIntegrator, f'mjINT_{integrator}'))
        self.m.opt.timestep = h
        self.n = int(round(T / h))
        self.python = python
        idx = self.plant.index
        self.rot, self.lnk = idx.rot, idx.lnk
        self.codes = np.array([f.code for f in params.frictions], dtype=np.int64)
        self.frp = np.ascontiguousarray(np.stack([f.as_array() for f in params.frictions]))
        self.tau_m = np.zeros(6)
        d = self.d
        self._args = (address(self.m), address(d), d.qpos, d.qvel, d.qfrc_applied,
                      d.qfrc_passive, self.rot, self.lnk, self.tau_m, self.codes, self.frp)
        mujoco.mj_forward(self.m, d)

    def reset(self, q, theta) -> None:
        d = self.d
        mujoco.mj_resetData(self.m, d)
        d.qpos[self.lnk], d.qpos[self.rot] = q, theta
        mujoco.mj_forward(self.m, d)

    def advance(self) -> None:
        if self.python:
            d = self.d
            _friction_into(d.qpos, d.qvel, d.qfrc_applied, d.qfrc_passive, self.rot, self.lnk,
                           self.tau_m, self.codes, self.frp)
            mujoco.mj_step(self.m, d, nstep=self.n)
        else:
            _mj_advance(MJ_STEP, *self._args, self.n)

    @property
    def tau_s(self) -> np.ndarray:
        return self.d.qfrc_passive[self.lnk]


class _KernelStepper:
    def __init__(self, params: ArmParams, h: float) -> None:
        self.plant = ArmPlant(replace(params, h=h), AWAY)
        self.m, self.d = self.plant.model, self.plant.data
        self.n = int(round(T / h))
        self.tau_m = self.plant.tau_m

    def reset(self, q, theta) -> None:
        self.plant.reset(q, theta)

    def advance(self) -> None:
        self.plant.advance(self.n)

    @property
    def tau_s(self) -> np.ndarray:
        return self.plant.tau_s


def _energy(m, d, idx) -> float:
    probe = mujoco.MjData(m)
    probe.qpos[:], probe.qvel[:] = d.qpos, d.qvel
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    mujoco.mj_forward(m, probe)
    m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    return float(np.sum(probe.energy))


def _release(stepper) -> None:
    q0 = np.asarray(ArmParams().contact_pose) + OFFSET
    stepper.reset(q0, q0 + 0.2)
    stepper.tau_m[:] = 0.0


def _drift(make) -> float:
    s = make(ArmParams(frictions=(NoFriction(),) * 6))
    _release(s)
    idx = s.plant.index
    e0 = _energy(s.m, s.d, idx)
    spring = 0.5 * 58.0 * 0.2 ** 2 * 6  # E(0) with gravity counted from the release pose
    worst = 0.0
    for k in range(int(10.0 / T)):
        s.advance()
        if k % 100 == 99:
            worst = max(worst, abs(_energy(s.m, s.d, idx) - e0))
    return worst / spring


def _stick_slip(make) -> np.ndarray:
    """tau_s over 2 s: tau_m swings +-0.8 N m around the static torque (sticks and slides)."""
    s = make(ArmParams())
    q0 = np.asarray(ArmParams().contact_pose)
    th0 = static_rotor_angles(s.m, s.plant.index, q0)
    s.reset(q0, th0)
    base = 58.0 * (th0 - q0)
    out = np.empty((int(2.0 / T), 6))
    phase = np.arange(6) * 0.7
    for k in range(out.shape[0]):
        s.tau_m[:] = base + 0.8 * np.sin(2 * math.pi * 1.5 * k * T + phase)
        s.advance()
        out[k] = s.tau_s
    return out


def _cost(stepper, ticks: int) -> float:
    t = time.process_time()
    for k in range(ticks):
        stepper.tau_m[:] = 0.2 * math.sin(k * 1e-3)
        stepper.advance()
    return (time.process_time() - t) / ticks * 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--ticks', type=int, default=2000, help='ticks per cost measurement')
    p.add_argument('--repeat', type=int, default=5, help='cost measurements per candidate, '
                   'taken in turn with the others; the least is printed (median beside it)')
    p.add_argument('--json', type=Path, help='also write the figures to this JSON file')
    args = p.parse_args()
    figures = {'ticks': args.ticks, 'repeat': args.repeat, 'candidates': []}
    candidates = []
    for h in (1e-4, 2.5e-4, 5e-4):
        candidates.append((f'kernel RK4, friction in stages, h = {h:g}',
                           lambda prm, h=h: _KernelStepper(prm, h)))
    for integ in ('RK4', 'EULER', 'IMPLICITFAST'):
        for h in (1e-4, 2.5e-4, 5e-4):
            candidates.append((f'mj_step {integ}, friction held per step, h = {h:g}',
                               lambda prm, i=integ, h=h: _MuJoCoStepper(prm, i, h, False)))
    candidates.append(('mj_step RK4 nstep=2 from Python, friction held per tick, h = 2.5e-4',
                       lambda prm: _MuJoCoStepper(prm, 'RK4', 2.5e-4, True)))
    reference = _stick_slip(lambda prm: _KernelStepper(prm, 2.5e-5))
    print(f'# bench_arm ({time.strftime("%H:%M")} wall clock; CPU per tick from '
          'time.process_time, machine shared)')
    steppers = []
    for _, make in candidates:
        s = make(ArmParams())
        _release(s)
        steppers.append(s)
    costs = [[] for _ in candidates]
    for _ in range(args.repeat):  # in turn, so that a busy spell does not hit one candidate
        for i, s in enumerate(steppers):
            costs[i].append(_cost(s, args.ticks))
    print(f'{"candidate":72s} {"us/tick":>8s} {"(median)":>9s} {"E drift":>9s} '
          f'{"max dtau_s":>11s}')
    for (name, make), c in zip(candidates, costs, strict=True):
        drift = _drift(make)
        err = float(np.max(np.abs(_stick_slip(make) - reference)))
        print(f'{name:72s} {min(c):8.1f} {np.median(c):9.1f} {100 * drift:8.4f}% '
              f'{err:9.2e} N m', flush=True)
        figures['candidates'].append({'candidate': name, 'us_per_tick': min(c),
                                      'us_per_tick_median': float(np.median(c)),
                                      'energy_drift': drift, 'max_dtau_s': err})
    # What else a node's tick costs, for the budget.
    plant = ArmPlant(ArmParams(), AWAY)
    loop = OuterLoop(ArmParams())
    loop.push(8.0)
    control = JointControllers([ControllerParams()] * 6)
    control.inputs[:, 6] = 1.0
    n = args.ticks
    outer, ctl = [], []
    for _ in range(args.repeat):
        t = time.process_time()
        for _ in range(n):
            loop.update(plant.q, plant.q_dot)
        outer.append((time.process_time() - t) / n * 1e6)
        t = time.process_time()
        for _ in range(n):
            control.step(T)
        ctl.append((time.process_time() - t) / n * 1e6)
    # The arm node's real-time period: two pieces (the command of the last period, then the
    # new one from the second RK4 step), one kernel call (ArmJoints.advance).
    joints = ArmJoints(plant)
    starts = np.array([0, 1], dtype=np.int64)
    taus = np.zeros((2, 6))
    n_on = np.full(6, 2, dtype=np.int64)
    pieces = []
    for _ in range(args.repeat):
        t = time.process_time()
        for _ in range(n):
            joints.advance(taus, starts, 2, 2, n_on)
        pieces.append((time.process_time() - t) / n * 1e6)
    python = []
    for _ in range(args.repeat):
        t = time.process_time()
        for _ in range(n):
            update_with_bindings(loop, plant.q, plant.q_dot)
        python.append((time.process_time() - t) / n * 1e6)
    ctl, outer, python, pieces = min(ctl), min(outer), min(python), min(pieces)
    print(f'{"arm node period, 2 steps in 2 pieces (ArmJoints.advance)":72s} {pieces:8.1f}')
    print(f'{"six joint controllers, JointControllers.step":72s} {ctl:8.1f}')
    print(f'{"outer loop, OuterLoop.update (jitted)":72s} {outer:8.1f}')
    print(f'{"outer loop, the same in Python (numpy and MuJoCo calls)":72s} {python:8.1f}')
    figures['node_tick_us'] = {
        'arm node period, 2 steps in 2 pieces (ArmJoints.advance)': pieces,
        'six joint controllers, JointControllers.step': ctl,
        'outer loop, OuterLoop.update (jitted)': outer,
        'outer loop, the same in Python (numpy and MuJoCo calls)': python}
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1, default=float))


if __name__ == '__main__':
    main()
