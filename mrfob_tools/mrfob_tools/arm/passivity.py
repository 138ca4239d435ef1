"""The question of issue 26: does the per-joint passivity guard keep the coupled arm stable.

The guard (:func:`mrfob_control.core.passivity.guard`, the rule of the controller node) judges
each joint alone, as the paper's one-degree-of-freedom system: J_r >= J_m (Lemma 1, the
environment port with the control port open and the control port with the environment
locked), the environment port with the PD closed (passive down to a smaller J_r), and the
sampled-data environment port at the controller period (passive for J_r omega_q T < 2 J_m
only, so a large J_r is warned). On the arm, a joint's "environment" is the rest of the arm
and the surface, coupled to every other joint.

:func:`guard_cases` runs MR-FOB (f_r = 0) at every joint with one joint's J_r forced past
the guard (the offline runner applies whatever it is given), on the stiff surface only, and
:func:`guard_rows` reports per run the guard's verdicts for the changed joint and the measured
energies: eps_frc = E_frc - E_MR-FOB per joint (eq. 19-20: < 0 when the observer put more
energy into the joint than its friction took out), the energy into the surface, and whether
the force loop still tracked, on the stiff surface (and on a frictionless plant, the paper's
worst case).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mrfob_control.core.friction import NoFriction
from mrfob_control.core.passivity import guard
from mrfob_sim.core.arm import ARM_JOINTS
from mrfob_tools import metrics as m
from mrfob_tools.arm.protocol import ArmController, ArmProtocol, default_controllers
from mrfob_tools.arm.runner import ArmRun, run_arm

__all__ = ['GuardCase', 'GuardRow', 'guard_cases', 'guard_protocol', 'guard_rows']


@dataclass(frozen=True)
class GuardCase:
    """One run: MR-FOB everywhere, joint ``joint`` (index, None: none) at J_r = ratio J_m.

    ``frictionless``: the plant without friction, the paper's worst case for passivity.
    """

    joint: int | None
    ratio: float
    controller: ArmController
    frictionless: bool = False

    def protocol(self, protocol: ArmProtocol) -> ArmProtocol:
        """Return ``protocol`` with the plant this case runs on."""
        if not self.frictionless:
            return protocol
        arm = replace(protocol.arm, frictions=(NoFriction(),) * protocol.arm.n)
        return replace(protocol, arm=arm)


@dataclass(frozen=True)
class GuardRow:
    """Guard verdicts and measured energies of one case."""

    label: str
    friction: str  # 'Table I' or 'none'
    joint: str  # the joint outside the guard, or '-'
    ratio: float  # its J_r / J_m
    accepted: bool  # the guard's decision (continuous time)
    pd_closed_passive: bool  # the PD-closed environment-port verdict alone
    sampled_passive: bool  # the sampled-data environment port at the controller period
    tracks: bool  # the run stayed finite and |F_d - F| < TRACKS [N] over its last 2 s
    max_force_error: float  # [N], max |F_d - F| over the last 2 s
    rmse_tau_joint: float  # [N m], RMSE of tau_ref - tau_s of the changed joint (joint 2 if none)
    min_eps_joint: float  # [J], min eps_frc of the changed joint
    min_eps_others: float  # [J], min eps_frc over the other joints
    E_env: float  # [J], energy into the surface over the run


def guard_protocol(base: ArmProtocol | None = None) -> ArmProtocol:
    """Return the protocol of the guard runs: the stiff window only."""
    return replace(ArmProtocol() if base is None else base, surfaces=('stiff',))


TRACKS = 1.0  # [N]: ten times the largest force error of the guarded run's last 2 s


def guard_cases(protocol: ArmProtocol, ratios=(0.9, 0.5, 0.2, 40.0), ratio_every_joint=0.2,
                joint: int = 1, frictionless=(1.1, 0.9, 0.5, 0.2)) -> list[GuardCase]:
    """Return the cases: all guarded; joint ``joint`` at each ratio; every joint at one ratio.

    Then, on the frictionless plant, joint ``joint`` at each of ``frictionless`` (1.1: every
    joint guarded).
    """
    base = next(c for c in default_controllers(protocol.arm) if c.label.endswith('f_r = 0'))
    base = ArmController('every joint guarded (J_r = 1.1 J_m)', base.joints)
    cases = [GuardCase(None, 1.1, base)]

    def case(i: int, ratio: float, frictionless: bool = False) -> GuardCase:
        if ratio == 1.1:
            label = 'every joint guarded, no friction' if frictionless else base.label
            return GuardCase(None, ratio, replace(base, label=label), frictionless)
        J_m = protocol.arm.actuators[i].J_m
        label = f'{ARM_JOINTS[i]} at J_r = {ratio:g} J_m' + (', no friction' * frictionless)
        return GuardCase(i, ratio, base.with_joint(i, label, J_r=ratio * J_m), frictionless)

    cases += [case(joint, r) for r in ratios]
    cases += [case(i, ratio_every_joint) for i in range(protocol.arm.n)
              if not (i == joint and ratio_every_joint in ratios)]
    cases += [case(joint, r, True) for r in frictionless]
    return cases


def guard_rows(protocol: ArmProtocol, cases, runs: list[ArmRun] | None = None
               ) -> tuple[list[GuardRow], list[ArmRun]]:
    """Run the cases (unless ``runs`` are given) and return their rows and runs."""
    if runs is None:
        runs = [run_arm(c.protocol(protocol), c.controller) for c in cases]
    rows = []
    T = protocol.period
    for c, run in zip(cases, runs, strict=True):
        i = 1 if c.joint is None else c.joint
        p = c.controller.joints[i]
        J_m, k = protocol.arm.actuators[i].J_m, protocol.arm.actuators[i].k
        verdict = guard(J_m, k, p.J_r, p.f_r, p.omega_q, sample_period=T)
        pd_closed = [v for v in verdict.continuous.verdicts if 'PD closed' in v.terminations]
        tail = m.window(run.t, run.t[-1] - 2.0, np.inf)
        err = np.abs(run.f_d[tail] - run.F[tail])
        max_err = float(np.nanmax(err)) if np.any(np.isfinite(err)) else float('nan')
        eps = run.eps_frc
        others = [j for j in range(protocol.arm.n) if j != i]
        e = run.tau_ref[:, i] - run.tau_s[:, i]
        rows.append(GuardRow(
            c.controller.label, 'none' if c.frictionless else 'Table I',
            '-' if c.joint is None else ARM_JOINTS[i], c.ratio,
            verdict.passive, all(v.passive for v in pd_closed),
            bool(verdict.sampled is not None and verdict.sampled.passive),
            bool(run.finite and max_err < TRACKS), max_err, m.rmse(e[np.isfinite(e)]),
            float(np.nanmin(eps[:, i])), float(np.nanmin(eps[:, others])),
            float(run.E_env[np.isfinite(run.E_env)][-1] - run.E_env[0])))
    return rows, runs
