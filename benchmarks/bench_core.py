"""Speed figures of the ROS-free core on the 30 s Fig. 7 scenario (prints, never asserts).

Targets: warm run >= 300x real time (<= 0.1 s), cold first run incl. compilation
< 5 s, 1000 parameter sets < 60 s on 2 cores; plus scipy.integrate.solve_ivp on the same model
in the same process, and the ratio; and the controller's tick cost for 1, 2 and 7 joints in
one kernel call against as many single-joint objects.

Run from the repository root:
    scripts/in_env python benchmarks/bench_core.py [--batch 1000] [--ivp-seconds 30]
        [--json PATH]

``--json`` also writes the printed figures (``benchmarks/report.py`` turns them into
docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_COLD = """
import time
t0 = time.perf_counter()
from mrfob_tools.offline.scenario import load_scenario
from mrfob_tools.offline.runner import simulate
sc = load_scenario('fig7')
simulate(sc.plant, sc.controllers[3].params, sc.reference)
print(time.perf_counter() - t0)
"""


def _cold(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir,
               PYTHONPATH=os.pathsep.join(str(ROOT / p) for p in
                                          ('mrfob_sim', 'mrfob_control', 'mrfob_tools')))
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, '-c', _COLD], env=env, check=True,
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    return wall, float(out.stdout.strip())


def _solve_ivp_run(sc, params, seconds: float):
    """Discrete controller (same ForceController) + solve_ivp(RK45) per control period."""
    from scipy.integrate import solve_ivp

    from mrfob_control.core.compensation import ForceController
    from mrfob_control.core.reference import evaluate
    from mrfob_sim.core.integrator import _coupled_rates, X_Q, X_THETA, X_THETA_DOT

    plant = sc.plant
    act = plant.actuator.as_array()
    fr = plant.friction
    fr_p = fr.as_array()
    env_t, env_p = plant.environment.as_arrays()
    T = plant.controller_period
    n = int(round(seconds / T))
    ctrl = ForceController(params)
    x = np.zeros(6)
    tau_e = np.empty(n)
    for k in range(n):
        t = k * T
        J_e, d_e, k_e = env_p[int(np.searchsorted(env_t, t + 1e-6 * T, side='right') - 1)]
        tau_e[k] = act[1] * (x[X_THETA] - x[X_Q])
        tau_m = ctrl.update(evaluate(sc.reference, t), tau_e[k], x[X_THETA], x[X_THETA_DOT], T)

        def rhs(_t, s, tau_m=tau_m, J_e=J_e, d_e=d_e, k_e=k_e):
            return _coupled_rates(s[0], s[1], s[2], s[3], s[4], tau_m, act[0], act[1],
                                  fr.code, fr_p, J_e, d_e, k_e)

        x = solve_ivp(rhs, (0.0, T), x, method='RK45', rtol=1e-9, atol=1e-12).y[:, -1]
    return tau_e


def _joint_tick_costs(counts=(1, 2, 7), ticks: int = 20000) -> list[dict]:
    """Print (and return) the controller tick cost for N joints: one kernel call vs N objects."""
    from mrfob_control.core.compensation import ControllerParams, ForceController
    from mrfob_control.core.joints import JointControllers

    p = ControllerParams(compensation='mrfob', J_r=0.154, f_r=0.26, omega_q=125.7,
                         tau_max=50.0)
    rows = []
    for n in counts:
        joints = JointControllers([p] * n)
        singles = [ForceController(p) for _ in range(n)]
        joints.inputs[:] = 0.1
        joints.inputs[:, 6] = 1.0  # valid (column I_VALID)
        t0 = time.perf_counter()
        for _ in range(ticks):
            joints.step(5e-4)
        vec = (time.perf_counter() - t0) / ticks
        t0 = time.perf_counter()
        for _ in range(ticks):
            for c in singles:
                c.update(0.1, 0.1, 0.1, 0.1, 5e-4)
        loop = (time.perf_counter() - t0) / ticks
        print(f'controller tick, {n} joint(s): {vec * 1e6:.1f} us in one kernel call '
              f'(JointControllers), {loop * 1e6:.1f} us as {n} ForceController objects '
              f'({loop / vec:.1f}x)')
        rows.append({'joints': n, 'kernel_us': vec * 1e6, 'objects_us': loop * 1e6,
                     'ratio': loop / vec})
    return rows


def _guard_cost(repeats: int = 20) -> dict[str, float]:
    """Print (and return) the time of the controller's passivity guard per parameter change."""
    from mrfob_control.core.passivity import guard

    out = {}
    for period in (None, 5e-4):
        guard(0.14, 58.0, 0.154, 0.0, 125.66, sample_period=period)  # warm caches
        t0 = time.perf_counter()
        for i in range(repeats):
            guard(0.14, 58.0, 0.154 + 1e-6 * i, 0.01 * i, 125.66, sample_period=period)
        what = 'continuous' if period is None else 'continuous + sampled 2 kHz'
        out[what] = (time.perf_counter() - t0) / repeats * 1e3
        print(f'passivity guard ({what}): {out[what]:.2f} ms per parameter change')
    return out


def main() -> int:
    """Print the benchmark figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--batch', type=int, default=1000, help='parameter sets in the sweep')
    parser.add_argument('--ivp-seconds', type=float, default=30.0,
                        help='simulated seconds for the solve_ivp comparison [s]')
    parser.add_argument('--only-joints', action='store_true',
                        help='only the per-tick cost of 1, 2 and 7 joint controllers')
    parser.add_argument('--json', type=Path, help='also write the figures to this JSON file')
    args = parser.parse_args()
    figures = {'joint_ticks': _joint_tick_costs(), 'guard_ms': _guard_cost()}

    def write() -> int:
        if args.json:
            args.json.write_text(json.dumps(figures, indent=1, default=float))
        return 0

    if args.only_joints:
        return write()

    with tempfile.TemporaryDirectory() as cache:
        wall, inner = _cold(cache)
        print(f'cold first run, empty numba cache (compile + 30 s run): {wall:.2f} s wall '
              f'process, {inner:.2f} s from first import')
        wall2, inner2 = _cold(cache)
        print(f'cold process, numba cache on disk:                      {wall2:.2f} s wall '
              f'process, {inner2:.2f} s from first import')
    figures['cold'] = {'empty_cache_s': wall, 'empty_cache_from_import_s': inner,
                       'cached_s': wall2, 'cached_from_import_s': inner2}

    from mrfob_control.core.compensation import ControllerParams
    from mrfob_tools import metrics
    from mrfob_tools.offline.runner import simulate, simulate_batch
    from mrfob_tools.offline.scenario import load_scenario

    sc = load_scenario('fig7')
    params = sc.controllers[3].params
    ref = simulate(sc.plant, params, sc.reference)
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        simulate(sc.plant, params, sc.reference)
        times.append(time.perf_counter() - t0)
    warm = min(times)
    n_rk4 = (sc.plant.n_ticks) * round(sc.plant.controller_period / sc.plant.h)
    print(f'warm 30 s Fig. 7 (monolithic RK4 1e-4 s, 2 kHz, recording 16 signals): '
          f'{warm * 1e3:.1f} ms (median {np.median(times) * 1e3:.1f} ms) -> '
          f'{sc.plant.duration / warm:.0f}x real time, {warm / n_rk4 * 1e9:.0f} ns per RK4 step')
    figures['warm'] = {'seconds_simulated': sc.plant.duration, 'best_ms': warm * 1e3,
                       'median_ms': float(np.median(times)) * 1e3,
                       'real_time_factor': sc.plant.duration / warm,
                       'ns_per_rk4_step': warm / n_rk4 * 1e9}

    rng = np.random.default_rng(0)
    sets = [ControllerParams(compensation='mrfob', J_r=float(jr), f_r=float(f),
                             omega_q=float(w), pd=dataclasses.replace(params.pd, P=float(p)))
            for jr, f, w, p in zip(rng.uniform(0.14, 0.3, args.batch),
                                   rng.uniform(0.0, 0.5, args.batch),
                                   rng.uniform(2 * np.pi * 5, 2 * np.pi * 50, args.batch),
                                   rng.uniform(2.0, 8.0, args.batch), strict=True)]
    simulate_batch(sc.plant, sets[:2], sc.reference)  # compile / load the parallel kernel
    t0 = time.perf_counter()
    out = simulate_batch(sc.plant, sets, sc.reference)
    batch = time.perf_counter() - t0
    from numba import get_num_threads
    print(f'batch of {args.batch} parameter sets (prange, {get_num_threads()} threads): '
          f'{batch:.1f} s ({batch / args.batch * 1e3:.1f} ms per set); best RMSE '
          f'{np.min(out["rmse_tau_err"]):.4f} N m, worst {np.max(out["rmse_tau_err"]):.4f} N m')
    figures['batch'] = {'sets': args.batch, 'threads': get_num_threads(), 'seconds': batch,
                        'ms_per_set': batch / args.batch * 1e3}

    t0 = time.perf_counter()
    ivp_tau_e = _solve_ivp_run(sc, params, args.ivp_seconds)
    ivp = time.perf_counter() - t0
    n = ivp_tau_e.size
    per_s_ivp = ivp / args.ivp_seconds
    per_s_rk4 = warm / sc.plant.duration
    extra = '' if args.ivp_seconds >= sc.plant.duration else \
        f' -> {per_s_ivp * sc.plant.duration:.0f} s extrapolated to {sc.plant.duration:g} s'
    print(f'solve_ivp RK45 (rtol 1e-9) per 2 kHz period, same model and controller: '
          f'{ivp:.1f} s for {args.ivp_seconds:g} s simulated{extra}')
    print(f'ratio solve_ivp / jitted RK4 (time per simulated second): '
          f'{per_s_ivp / per_s_rk4:.0f}x; tau_e RMSE between them over {args.ivp_seconds:g} '
          f's: {metrics.rmse(ivp_tau_e, ref.tau_e[:n]):.2e} N m')
    figures['solve_ivp'] = {'seconds_simulated': args.ivp_seconds, 'wall_s': ivp,
                            'ratio': per_s_ivp / per_s_rk4,
                            'tau_e_rmse': metrics.rmse(ivp_tau_e, ref.tau_e[:n])}
    return write()


if __name__ == '__main__':
    sys.exit(main())
