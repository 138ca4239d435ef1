"""The stability bound of the sampled loop (core.passivity.stability): figures for the docs.

Prints, for the controller's validation preset at 2 kHz (J_r 0.154, f_r 0.26, P 5, D 0.1 s,
omega_d 628.3 rad/s, J_m 0.14, k 58; ``mrfob_control/config/validation.yaml``):

1. the omega_q bound per timing: the closed form of the free end and the exact range of the
   whole loop (free and locked, PD, f_r);
2. the model against time-domain runs with the project's kernels 0.5 % on each side of the
   bound: the controller's ``ForceController`` (controller_step) on the simulator's RK4
   actuator (``mrfob_tools.offline.sampled_loop``), and the offline runner itself (lockstep's
   loop) against a 1e9 kg m^2 environment;
3. the worst pole over passive environments between the two terminations (J_e, k_e, d_e);
4. the loop of a starved real-time controller: ticks dt apart with P, D and omega_q scaled by
   ``compensation.gain_scale`` (gain_scale_interval 2 ms);
5. whether a stable set can fail the guard's sampled-data passivity check (the warning).

Never asserts (tests/control/test_loop_stability.py does); a few seconds.

    scripts/in_env python benchmarks/loop_stability.py
"""

from __future__ import annotations

import math

import numpy as np

from mrfob_control.core.compensation import ControllerParams, gain_scale
from mrfob_control.core.friction import NoFriction
from mrfob_control.core.passivity import (
    EnvironmentImpedance,
    EnvironmentLocked,
    free_end_omega_q,
    loop_poles,
    LoopTiming,
    SpringEndFree,
    stable_omega_q,
    SystemParams,
)
from mrfob_control.core.passivity.stability import _worst
from mrfob_control.core.pd import PDParams
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
from mrfob_sim.core.integrator import N_STATE
from mrfob_tools.offline.runner import PlantSetup, simulate
from mrfob_tools.offline.sampled_loop import FREE_END_K, run_sampled_loop

J_M, K, T = 0.14, 58.0, 5e-4
J_R, F_R, OMEGA_Q = 0.154, 0.26, 2 * math.pi * 20
PD = PDParams(P=5.0, D=0.1)
TIMINGS = (('no delay (refuses)', LoopTiming(T)),
           ('1 tick, applied (warns: real time, mrfob)', LoopTiming(T, 1, 'applied')),
           ('1 tick, command (warns: real time, joint_state)', LoopTiming(T, 1, 'command')),
           ('2 ticks, applied', LoopTiming(T, 2, 'applied')),
           ('2 ticks, command', LoopTiming(T, 2, 'command')),
           ('no delay, velocity estimated', LoopTiming(T, velocity='estimated')))


def _params(omega_q: float, f_r: float = F_R) -> SystemParams:
    return SystemParams(J_m=J_M, k=K, J_r=J_R, f_r=f_r, omega_q=omega_q)


def bounds() -> None:
    """Table 1: the omega_q bound per timing."""
    print('## 1. omega_q bound at 2 kHz, validation preset (J_r omega_q T / J_m in brackets)')
    print('| timing | closed form, free end, f_r = 0 [rad/s] | exact, free and locked '
          '[rad/s] |')
    print('|---|---|---|')
    for label, timing in TIMINGS:
        closed = free_end_omega_q(_params(OMEGA_Q, 0.0), timing)
        _, high = stable_omega_q(_params(OMEGA_Q), PD, timing)
        c = '-' if closed is None else f'{closed:.6g} [{J_R * closed * T / J_M:.4g}]'
        print(f'| {label} | {c} | {high:.6g} [{J_R * high * T / J_M:.4g}] |')


def _run(omega_q: float, locked: bool, timing: LoopTiming) -> np.ndarray:
    ctl = ControllerParams(compensation='mrfob', J_r=J_R, f_r=0.0, omega_q=omega_q, pd=PD)
    return run_sampled_loop(ctl, timing, J_M, K if locked else FREE_END_K, 3000)


def _rate(x: np.ndarray) -> float:
    d = np.abs(np.diff(x, 4))  # the fast (observer) modes; the mechanical ones filtered out
    return (math.log(d[2500:2990].max()) - math.log(d[500:1000].max())) / 2000.0


def _fast_radius(omega_q, timing, env) -> float:
    poles = loop_poles(_params(omega_q, 0.0), PD, timing, env)
    return max(abs(p) for p in poles if abs(np.angle(p)) > 1.0)


def time_domain() -> None:
    """Table 2: growth per tick, model against the kernels."""
    print('\n## 2. growth per tick 0.5 % inside / outside the bound (f_r = 0): ln |z| of the '
          "model's fast pole, and measured (4th difference of tau_m, ticks 500-3000)")
    print('| timing | end | omega_q [rad/s] | model | ForceController + RK4 | offline runner |')
    print('|---|---|---|---|---|---|')
    for label, timing in TIMINGS[:3]:
        for locked, env in ((True, EnvironmentLocked()), (False, SpringEndFree())):
            _, high = stable_omega_q(_params(OMEGA_Q, 0.0), PD, timing, terminations=(env,))
            for side in (-1, 1):
                w = high * (1 + 0.005 * side)
                model = math.log(_fast_radius(w, timing, env))
                kernel = _rate(_run(w, locked, timing))
                offline = '-'
                if locked and timing.observer_torque == 'command':
                    offline = f'{_rate(_offline(w, timing)):.5f}'
                print(f'| {label} | {"locked" if locked else "free"} | {w:.6g} | '
                      f'{model:.5f} | {kernel:.5f} | {offline} |')


def _offline(omega_q: float, timing: LoopTiming) -> np.ndarray:
    """tau_m of the offline runner (lockstep's loop) against a 1e9 kg m^2 (locked) end."""
    env = EnvironmentSchedule.constant(EnvironmentParams(J_e=1e9, k_e=0.0))
    plant = PlantSetup(ActuatorParams(J_m=J_M, k=K), NoFriction(), env, duration=2999 * T,
                       controller_period=T, h=T / 20, delay=timing.delay == 1)
    ctl = ControllerParams(compensation='mrfob', J_r=J_R, f_r=0.0, omega_q=omega_q, pd=PD)
    x0 = np.zeros(N_STATE)
    x0[1] = 1.0
    r = simulate(plant, ctl, np.zeros(plant.n_ticks), x0=x0, allow_unstable=True)
    return r.tau_m


def environments() -> None:
    """Table 3: the worst pole over passive environments."""
    print('\n## 3. largest |z| over passive environments, validation preset at 2 kHz '
          '(J_e 1e-5..1e3 kg m^2, k_e 0..1e5 N m/rad, d_e 0..1 N m s/rad)')
    print('| timing | free / locked | worst environment | there | there, observer off | with '
          'd_e >= 0.01 |')
    print('|---|---|---|---|---|---|')
    envs = [EnvironmentImpedance(J_e, d_e, k_e) for J_e in np.logspace(-5, 3, 17)
            for k_e in (0.0, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5)
            for d_e in (0.0, 1e-3, 1e-2, 0.1, 1.0)]
    for label, timing in TIMINGS[:3]:
        ends = _worst(_params(OMEGA_Q), PD, timing, (SpringEndFree(), EnvironmentLocked()), 0.0)
        radii = [_worst(_params(OMEGA_Q), PD, timing, (e,), 0.0)[0] for e in envs]
        i = int(np.argmax(radii))
        damped = max(r for r, e in zip(radii, envs, strict=True) if e.d_e >= 0.01)
        pd_alone = _worst(_params(1e-6), PD, timing, (envs[i],), 0.0)[0]  # omega_q -> 0
        print(f'| {label} | {ends[0]:.6f} | {envs[i].describe()} | {radii[i]:.6f} | '
              f'{pd_alone:.6f} | {damped:.6f} |')


def starved() -> None:
    """Table 4: ticks dt apart with the gains scaled as the real-time node does."""
    print('\n## 4. ticks dt apart, P, D, omega_q scaled by gain_scale(dt, 2 ms) as the '
          'real-time node does: largest |z| without delay / with one tick (applied)')
    dts = (5e-4, 1e-3, 2e-3, 4e-3, 8e-3, 2e-2)
    print('| omega_q [rad/s] | ' + ' | '.join(f'dt {dt * 1e3:g} ms' for dt in dts) + ' |')
    print('|---|' + '---|' * len(dts))
    for omega_q in (OMEGA_Q, 2 * math.pi * 100, 900.0, 1000.0, 2000.0, 3000.0):
        cells = []
        for dt in dts:
            s = gain_scale(dt, 2e-3)
            pd = PDParams(P=PD.P * s, D=PD.D * s, omega_d=PD.omega_d)
            radii = [_worst(_params(omega_q * s), pd, timing,
                            (SpringEndFree(), EnvironmentLocked()), 0.0)[0]
                     for timing in (LoopTiming(dt), LoopTiming(dt, 1, 'applied'))]
            cells.append(' / '.join(f'{r:.4f}' + ('!' if r > 1 + 1e-9 else '') for r in radii))
        print(f'| {omega_q:.5g} | ' + ' | '.join(cells) + ' |')
    print('(! = unstable)')


def sampled_passivity_vs_stability() -> None:
    """Table 5: count the stable sets whose sampled-data check fails (the warning)."""
    from mrfob_control.core.passivity import guard

    print('\n## 5. sets passive in continuous time, J_r/J_m 1-8 x omega_q 50-5000 rad/s x f_r '
          '0, 0.26, 2 (2 kHz, no delay): sampled-data check vs stability')
    counts = {}
    for f_r in (0.0, 0.26, 2.0):
        for ratio in np.linspace(1.0, 8.0, 15):
            for omega_q in np.geomspace(50.0, 5000.0, 15):
                v = guard(J_M, K, ratio * J_M, f_r, omega_q, sample_period=T)
                if v.passive:
                    key = (v.stable, v.sampled.passive)
                    counts[key] = counts.get(key, 0) + 1
    for (stable, passive), n in sorted(counts.items()):
        print(f'- stable {stable}, sampled-data passive {passive}: {n} sets')


def main() -> int:
    """Print the five tables."""
    bounds()
    time_domain()
    environments()
    starved()
    sampled_passivity_vs_stability()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
