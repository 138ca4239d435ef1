"""The tuning: passivity filter, sweep of the kept settings, objective, Pareto front, choice."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import time

import numpy as np

from mrfob_tools.tuning.admissible import admissibility, Admissibility, guard_verdicts
from mrfob_tools.tuning.pareto import objective, pareto_front
from mrfob_tools.tuning.problem import TuneError, TuneProblem
from mrfob_tools.tuning.sweep import run_sweep

__all__ = ['TuneResult', 'tune']


@dataclass(frozen=True)
class TuneResult:
    """Every setting with its passivity margin, metrics, objective; the chosen one."""

    problem: TuneProblem
    settings: np.ndarray  # rows J_r [kg m^2], f_r [N m s/rad], omega_q [rad/s]
    paper: int  # row of the paper's setting
    admissible: Admissibility
    metrics: np.ndarray  # rows as settings, columns kernel.METRICS (NaN: not simulated)
    objective: np.ndarray  # J [N m] (NaN: not simulated)
    front: np.ndarray  # bool: Pareto front
    chosen: int  # row of the chosen setting
    guard: tuple  # check_mrfob_parameters of the chosen: (cont ok, reason, sampled ok, reason)
    seconds_passivity: float
    seconds_sweep: float
    scheduler: str | None

    @property
    def n_simulated(self) -> int:
        """Number of settings simulated (the kept ones)."""
        return int(np.count_nonzero(self.admissible.kept))


def _step_size(problem: TuneProblem) -> float:
    from mrfob_control.core.reference import evaluate

    r = np.asarray(evaluate(problem.reference, problem.plant.t), dtype=float)
    jumps = np.abs(np.diff(r))
    jumps = jumps[jumps > 0.0]
    return float(np.mean(jumps)) if jumps.size and jumps.size < 0.01 * r.size else 0.0


def tune(problem: TuneProblem, *, scheduler: str | None = None, chunk: int = 100,
         progress: bool = True, log: Callable[[str], None] | None = None) -> TuneResult:
    """Filter, sweep and choose (see :mod:`.admissible`, :mod:`.sweep`, :mod:`.pareto`)."""
    say = log or (lambda _m: None)
    settings, paper = problem.settings()
    t0 = time.perf_counter()
    adm = admissibility(settings, problem.J_m, problem.k, problem.period, problem.margin)
    t_pass = time.perf_counter() - t0
    kept = np.flatnonzero(adm.kept)
    say(f'{settings.shape[0]} settings, {kept.size} pass the guard with margin '
        f'{problem.margin:g} ({t_pass:.1f} s)')
    if not np.any(adm.kept[:paper]):  # the grid itself must hold a passive setting
        lo = float(np.nanmin(adm.J_lo))
        msg = (f'no setting of the sweep passes the passivity checks with margin '
               f'{problem.margin:g}: J_r must reach at least {(1 + problem.margin) * lo:.4g} '
               f'kg m^2 ({(1 + problem.margin) * lo / problem.J_m:.3g} J_m)')
        raise TuneError(msg)
    metrics = np.full((settings.shape[0], 5), np.nan)
    t0 = time.perf_counter()
    metrics[kept] = run_sweep(problem, settings[kept], scheduler=scheduler, chunk=chunk,
                              progress=progress, log=say)
    t_sweep = time.perf_counter() - t0
    J = np.where(adm.kept, objective(metrics, _step_size(problem)), np.nan)
    chosen = int(np.nanargmin(J))
    s = settings[chosen]
    verdict = guard_verdicts(problem.J_m, problem.k, float(s[0]), float(s[1]), float(s[2]),
                             problem.period)
    if not (verdict[0] and verdict[2]):  # the bisection and the guard must agree
        msg = f'chosen setting refused by the guard: {verdict[1]}; {verdict[3]}'
        raise TuneError(msg)
    return TuneResult(problem, settings, paper, adm, metrics, J,
                      pareto_front(metrics, adm.margin, adm.kept), chosen, verdict, t_pass,
                      t_sweep, scheduler)
