"""Which settings the controller's passivity guard accepts, and with how much margin.

The guard (``ControllerNode._check_passivity``) accepts an MR-FOB setting when
:func:`mrfob_control.core.passivity.check_mrfob_parameters` finds the environment and control
ports passive in continuous time (J_m and k nominal, no friction: the worst case) and warns when
the sampled-data check at the controller period (:func:`sampled_guard_cases`) fails. The sweep
keeps only settings that pass **both**, with a margin: for each (f_r, omega_q) the J_r for
which all of the guard's cases are passive form an interval [J_lo, J_hi] (J_hi from the
sampled-data bound, about J_r omega_q T <= 2 J_m; infinite in continuous time), and

    margin(J_r) = min(J_r / J_lo - 1, J_hi / J_r - 1),   kept iff margin >= m.

J_lo and J_hi are found on the guard's exact test (``is_passive`` on the same cases
``check_mrfob_parameters`` builds): a log grid of J_r (8 per decade), then bisection in log J_r
to a relative 1e-4 at both ends of the first passing run. The interval found for one f_r is
only verified for the next f_r at the same omega_q (a few tests; grid and bisection again if
an end moved). The chosen setting is checked again with
``check_mrfob_parameters`` itself (:func:`guard_verdicts`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from mrfob_control.core.passivity import check_mrfob_parameters, is_passive, SystemParams, \
    sampled_guard_cases, Sampling

__all__ = ['Admissibility', 'admissibility', 'guard_verdicts']

_RTOL = 1e-4  # relative width of the bisection brackets


@dataclass(frozen=True)
class Admissibility:
    """J_r intervals per setting and the resulting margins."""

    J_lo: np.ndarray  # smallest passive J_r of each setting's (f_r, omega_q) [kg m^2]
    J_hi: np.ndarray  # largest passive J_r (inf: none found below 1e3 J_m) [kg m^2]
    margin: np.ndarray  # margin(J_r) [-]; negative: the guard refuses (or only warns)
    kept: np.ndarray  # bool: margin >= m


class _Guard:
    def __init__(self, J_m: float, k: float, T: float) -> None:
        self.J_m, self.k, self.T = J_m, k, T
        report = check_mrfob_parameters(J_m, k, 2.0 * J_m, 0.0, 100.0)
        self.cases = tuple(v.case for v in report.verdicts)
        self.sampled = sampled_guard_cases()

    def passes(self, J_r: float, f_r: float, omega_q: float) -> bool:
        p = SystemParams(J_m=self.J_m, k=self.k, J_r=J_r, f_r=f_r, omega_q=omega_q)
        return all(is_passive(p, c) for c in self.cases) and \
            all(is_passive(p, c, Sampling(self.T)) for c in self.sampled)


def _bisect(ok, fail: float, good: float) -> float:
    """Return the passing end of [fail, good] (log bisection to _RTOL)."""
    while abs(math.log(good / fail)) > _RTOL:
        mid = math.sqrt(fail * good)
        if ok(mid):
            good = mid
        else:
            fail = mid
    return good


def _interval(ok, J_m: float, top: float, hint: tuple[float, float] | None
              ) -> tuple[float, float]:
    """Return [J_lo, J_hi] of the first run of passing J_r (J_hi = inf beyond ``top``).

    ``hint``: the interval of a neighbouring (f_r, omega_q), accepted if its ends still are
    ends here (two to four tests); otherwise a log grid (8 per decade) and bisections.
    """
    def is_lower_end(x):
        return ok(x) and not ok(x * (1.0 - 2.0 * _RTOL))

    if hint is not None and math.isfinite(hint[0]) and is_lower_end(hint[0]):
        hi = hint[1]
        if (not math.isfinite(hi) and ok(top)) or \
                (math.isfinite(hi) and ok(hi) and not ok(hi * (1.0 + 2.0 * _RTOL))):
            return hint
    grid = J_m * np.geomspace(0.25, max(64.0, 2.0 * top / J_m), 61)
    flags = [ok(float(g)) for g in grid]
    if not any(flags):
        return math.inf, math.inf
    i = flags.index(True)
    j = i
    while j + 1 < len(flags) and flags[j + 1]:
        j += 1
    lo = float(grid[0]) if i == 0 else _bisect(ok, float(grid[i - 1]), float(grid[i]))
    hi = math.inf if j == len(flags) - 1 else _bisect(ok, float(grid[j + 1]), float(grid[j]))
    return lo, hi


def admissibility(settings: np.ndarray, J_m: float, k: float, T: float,
                  margin: float) -> Admissibility:
    """Intervals and margins of ``settings`` (rows J_r, f_r, omega_q) for the guard at T."""
    guard = _Guard(J_m, k, T)
    n = settings.shape[0]
    J_lo, J_hi = np.empty(n), np.empty(n)
    top = float(np.max(settings[:, 0])) * (1.0 + margin) * 1.01
    pairs: dict[tuple[float, float], tuple[float, float]] = {}
    hints: dict[float, tuple[float, float]] = {}
    for i, (_, f_r, wq) in enumerate(settings):
        key = (float(f_r), float(wq))
        if key not in pairs:
            def ok(J_r, f_r=key[0], wq=key[1]):
                return guard.passes(J_r, f_r, wq)
            pairs[key] = _interval(ok, J_m, top, hints.get(key[1]))
            hints.setdefault(key[1], pairs[key])
        J_lo[i], J_hi[i] = pairs[key]
    J_r = settings[:, 0]
    with np.errstate(invalid='ignore', divide='ignore'):
        m = np.minimum(J_r / J_lo - 1.0, J_hi / J_r - 1.0)
    m = np.where(np.isfinite(J_lo), m, -np.inf)
    return Admissibility(J_lo, J_hi, m, m >= margin)


def guard_verdicts(J_m: float, k: float, J_r: float, f_r: float, omega_q: float,
                   T: float) -> tuple[bool, str, bool, str]:
    """Return the guard's own (continuous passive, reason, sampled passive, reason)."""
    cont = check_mrfob_parameters(J_m, k, J_r, f_r, omega_q)
    samp = check_mrfob_parameters(J_m, k, J_r, f_r, omega_q, sample_period=T,
                                  cases=sampled_guard_cases())
    return cont.passive, cont.reason, samp.passive, samp.reason
