"""Running the sweep: chunks of settings through the jitted batch kernel, locally or on Dask.

Every chunk is one call of :func:`mrfob_tools.tuning.kernel.sweep_kernel` (numba prange over
its settings) with the same plant payload, so a setting's metrics depend on nothing but the
setting: the local run and a run on a Dask cluster (``dask.distributed``; the payload is
scattered once to every worker, one task per chunk) give identical numbers. A progress bar
(tqdm) counts finished settings.

Sizing (see docs/identification.md for the measured numbers): a setting of the 30 s Fig. 7
protocol at 2 kHz with the 1e-4 s RK4 step costs t_s of CPU time (300,000 RK4 steps) and,
while it runs, 16 x 60,001 x 8 B = 7.7 MB for its trajectory; a chunk of c settings on a worker
with p threads holds p trajectories at a time. The payload (reference and plant) is under
1 MB. Chunks of 100-500 settings keep the scheduler's per-task overhead (milliseconds) far
below the chunk's run time (c t_s / p).
"""

from __future__ import annotations

from collections.abc import Callable
import math

import numba
import numpy as np

from mrfob_control.core.compensation import C_F_R, C_J_R, C_OMEGA_Q, ControllerParams
from mrfob_control.core.reference import evaluate
from mrfob_sim.core.integrator import coupling_code, N_STATE, n_substeps
from mrfob_tools.offline.kernels import N_FIELDS
from mrfob_tools.tuning.kernel import METRICS, sweep_kernel
from mrfob_tools.tuning.problem import TuneProblem

__all__ = ['evaluate_chunk', 'payload', 'run_sweep']


def payload(problem: TuneProblem) -> dict:
    """Return the arrays every chunk needs (plant, reference, base controller vector)."""
    plant = problem.plant
    env_t, env_p = plant.environment.as_arrays()
    base = ControllerParams(compensation='mrfob', pd=problem.pd, model=problem.model)
    T = plant.controller_period
    return {
        'x0': np.zeros(N_STATE), 'act_p': plant.actuator.as_array(),
        'fr_code': int(plant.friction.code), 'fr_p': plant.friction.as_array(),
        'env_t': env_t, 'env_p': env_p, 'cp': base.as_array(),
        'tau_ref': np.ascontiguousarray(evaluate(problem.reference, plant.t), dtype=float),
        'T': T, 'n_sub': n_substeps(T, plant.h), 'coupling': coupling_code(plant.coupling),
        'delay': bool(plant.delay), 'velocity_given': bool(plant.velocity_given),
        'min_ticks': int(math.ceil(problem.min_step / T - 1e-9)),
        'fraction': float(problem.steady_fraction),
    }


def evaluate_chunk(p: dict, settings: np.ndarray) -> np.ndarray:
    """Return the (n, len(METRICS)) metrics of ``settings`` (rows J_r, f_r, omega_q)."""
    cp = np.ascontiguousarray(np.tile(p['cp'], (settings.shape[0], 1)))
    cp[:, C_J_R], cp[:, C_F_R], cp[:, C_OMEGA_Q] = settings[:, 0], settings[:, 1], \
        settings[:, 2]
    buffers = np.empty((numba.get_num_threads(), N_FIELDS, p['tau_ref'].size))
    return sweep_kernel(p['x0'], p['act_p'], p['fr_code'], p['fr_p'], p['env_t'], p['env_p'],
                        cp, p['tau_ref'], p['T'], p['n_sub'], p['coupling'], p['delay'],
                        p['velocity_given'], p['min_ticks'], p['fraction'], buffers)


def _chunks(n: int, size: int) -> list[slice]:
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


def run_sweep(problem: TuneProblem, settings: np.ndarray, *, scheduler: str | None = None,
              chunk: int = 100, progress: bool = True,
              log: Callable[[str], None] | None = None) -> np.ndarray:
    """Return the metrics (rows as ``settings``, columns METRICS) of every setting.

    ``scheduler``: address of a Dask scheduler (``tcp://host:port``) or None for this process.
    """
    from tqdm import tqdm

    p = payload(problem)
    out = np.empty((settings.shape[0], len(METRICS)))
    parts = _chunks(settings.shape[0], max(1, int(chunk)))
    bar = tqdm(total=settings.shape[0], unit='setting', disable=not progress,
               desc='sweep' if scheduler is None else 'sweep (dask)')
    try:
        if scheduler is None:
            for s in parts:
                out[s] = evaluate_chunk(p, settings[s])
                bar.update(s.stop - s.start)
        else:
            from dask.distributed import as_completed, Client

            with Client(scheduler, timeout='30s') as client:
                if log:
                    workers = client.scheduler_info().get('workers', {})
                    log(f'dask: {len(workers)} workers at {scheduler}')
                shared = client.scatter(p, broadcast=True)
                futures = {client.submit(evaluate_chunk, shared, settings[s], pure=False): s
                           for s in parts}
                for future in as_completed(futures):
                    s = futures[future]
                    out[s] = future.result()
                    bar.update(s.stop - s.start)
    finally:
        bar.close()
    return out
