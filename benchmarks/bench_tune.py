"""Speed and accuracy figures of identify and tune (prints, never asserts).

- identification: the protocol simulated offline with the default sensor noise, for Table I's
  validation column, its simulation column (LuGre) and a non-Table-I set; estimates against
  the truth, with their 95 % intervals and the identify wall time;
- tune: the default sweep (1,001 settings of the 30 s Fig. 7 protocol at 2 kHz) on this
  machine and on a 2-worker local Dask cluster (processes), the per-setting cost, and the
  sizing of a 160,000-setting sweep (20 points in each of four dimensions) from it.

Run from the repository root (the numba caches warm on the first run):
    scripts/in_env python benchmarks/bench_tune.py [--settings 1001] [--skip-dask]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests' / 'identification'))  # the offline protocol runner
sys.path.insert(0, str(ROOT / 'tests' / 'tuning'))

TRUTHS = {
    'Table I validation (eq. 21)': (('stribeck', 'validation', 0.14, {}),
                                    {'J_m': 0.14, 'f_c': 0.401, 'f_s': 0.439, 'v_s': 0.01,
                                     'f_m': 0.26}),
    'Table I simulation (LuGre)': (('lugre', 'simulation', 0.14, {}),
                                   {'J_m': 0.14, 'sigma_0': 260.0, 'sigma_1': 0.6,
                                    'f_c': 0.4, 'f_s': 0.5, 'v_s': 0.1, 'f_m': 0.01}),
    'second set (eq. 21)': (('stribeck', 'validation', 0.09,
                             {'f_c': 0.25, 'f_s': 0.35, 'v_s': 0.03, 'f_m': 0.08}),
                            {'J_m': 0.09, 'f_c': 0.25, 'f_s': 0.35, 'v_s': 0.03,
                             'f_m': 0.08}),
}


def identification() -> None:
    from offline_runs import offline_record

    from mrfob_tools.identification import ExcitationParams, identify

    print('## identification (offline protocol, 2 kHz, noise 1e-4 rad, 2e-3 rad/s, '
          '5e-3 N m)\n')
    for label, ((model, preset, J_m, overrides), truth) in TRUTHS.items():
        rec = offline_record(model, preset, J_m=J_m, excitation=ExcitationParams(),
                             rate_hz=2000.0, **overrides)
        t0 = time.perf_counter()
        result = identify([rec])
        wall = time.perf_counter() - t0
        fit = result.fits['lugre' if model == 'lugre' else 'stribeck']
        print(f'{label}: chosen {result.cv.chosen}, identify {wall:.1f} s')
        for name, want in truth.items():
            lo, hi = fit.interval(name)
            print(f'  {name:8s} truth {want:<8g} estimate {fit[name]:<10.5g} '
                  f'({100 * (fit[name] / want - 1):+6.2f} %)  95 % [{lo:.5g}, {hi:.5g}]')
        print()


def sweep(n_settings: int, skip_dask: bool) -> None:
    from tune_inputs import write_friction

    from mrfob_tools.tuning.problem import build_problem
    from mrfob_tools.tuning.sweep import run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        problem = build_problem(write_friction(Path(tmp) / 'friction.yaml'))
    settings = problem.settings()[0][:n_settings]
    print(f'## tune sweep: {settings.shape[0]} settings of Fig. 7 (30 s, 2 kHz, RK4 1e-4 s)\n')
    run_sweep(problem, settings[:4], progress=False)  # compile / load the numba cache
    t0 = time.perf_counter()
    local = run_sweep(problem, settings, progress=False)
    t_local = time.perf_counter() - t0
    per = t_local / settings.shape[0]
    print(f'this machine (numba prange, 2 cores): {t_local:.1f} s, {1e3 * per:.1f} ms per '
          'setting')
    if not skip_dask:
        from dask.distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          host='127.0.0.1', dashboard_address=None) as cluster:
            run_sweep(problem, settings[:4], scheduler=cluster.scheduler_address,
                      progress=False)  # workers load the numba cache
            t0 = time.perf_counter()
            remote = run_sweep(problem, settings, scheduler=cluster.scheduler_address,
                               progress=False)
            t_dask = time.perf_counter() - t0
        same = np.array_equal(local, remote, equal_nan=True)
        print(f'Dask LocalCluster, 2 worker processes: {t_dask:.1f} s, results identical: '
              f'{same}')
    cpu = per * 2  # two cores busy during the local run
    n = 20**4
    print(f'\n160,000 settings (20^4): {n * cpu / 3600:.1f} core-hours at {1e3 * cpu:.0f} ms '
          f'of CPU per setting; on 32 workers x 4 cores: {n * cpu / 128 / 60:.0f} min. '
          'Memory: 7.7 MB trajectory buffer per numba thread, < 1 MB payload per worker, '
          '40 B of metrics per setting (6.4 MB in all). Chunks of 250 settings: 640 tasks, '
          f'{250 * cpu / 4:.0f} s each on a 4-core worker.')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--settings', type=int, default=1001)
    parser.add_argument('--skip-dask', action='store_true')
    parser.add_argument('--skip-identification', action='store_true')
    args = parser.parse_args()
    if not args.skip_identification:
        identification()
    sweep(args.settings, args.skip_dask)


if __name__ == '__main__':
    main()
