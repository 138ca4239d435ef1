"""Verdicts of one port: stability, the exact sign test, the minimum of Re[Z], the J_r margin."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
import math

import numpy as np

from .port import port_model, PortModel, Positivity, positivity
from .scan import passing_run
from .terminations import (
    Case,
    ControlOpen,
    EnvironmentLocked,
    FrictionViscous,
    Sampling,
    SystemParams,
)

__all__ = ['JrMargin', 'PortVerdict', 'check_port', 'is_passive', 'jr_margin']

# Relative distance of a pole from the imaginary axis below which it counts as on the axis.
_AXIS_RTOL = 1e-11
# Residue (relative to the largest one) below which a mode is hidden from the port.
_HIDDEN_RTOL = 1e-9


@dataclass(frozen=True)
class JrMargin:
    """Range of J_r [kg m^2] for which the port is passive, other parameters fixed."""

    J_r_min: float | None  # smallest passive J_r; None: none in the searched range
    J_r_max: float | None  # largest passive J_r of that run; None: passive up to the search end
    searched: tuple[float, float]  # J_r range searched [kg m^2]
    interval: bool  # True if the passive grid points form one run [J_r_min, J_r_max]
    method: str

    def describe(self) -> str:
        """Return e.g. 'J_r >= 0.14 kg m^2' or 'no J_r in [...] kg m^2'."""
        lo, hi = self.searched
        if self.J_r_min is None:
            return f'no J_r in [{lo:.3g}, {hi:.3g}] kg m^2'
        low = f'{self.J_r_min:.6g}' if self.J_r_min > lo else f'<= {lo:.3g} (search end)'
        if self.J_r_max is None:
            text = f'J_r >= {self.J_r_min:.6g} kg m^2' if self.J_r_min > lo else \
                f'every J_r in [{lo:.3g}, {hi:.3g}] kg m^2'
        else:
            text = f'J_r in [{low}, {self.J_r_max:.6g}] kg m^2'
        return text if self.interval else text + ' (passive set not one interval)'


@dataclass(frozen=True)
class PortVerdict:
    """Verdict of one port under one set of terminations."""

    port: str
    case: Case
    sampling: Sampling | None
    passive: bool
    stable: bool  # no pole of the port (or hidden mode) in Re > 0 / |z| > 1
    min_re: float  # minimum of Re[Z(j w)] over w (unit of the port impedance)
    w_min: float  # w [rad/s] where the minimum occurs (inf: w -> infinity, pi/T sampled)
    reason: str  # human-readable; names the violated condition when not passive
    poles: tuple[complex, ...]  # poles of the port (s, or z when sampled)
    hidden_modes: tuple[complex, ...]  # closed-loop modes not seen at the port
    unit: str
    margin: JrMargin | None = None

    @property
    def terminations(self) -> str:
        """The terminations of the other ports as one line."""
        return self.case.describe()

    def summary(self) -> str:
        """Return 'port [terminations] (sampling): PASSIVE|NOT PASSIVE - reason'."""
        samp = f' ({self.sampling.describe()})' if self.sampling else ''
        word = 'PASSIVE' if self.passive else 'NOT PASSIVE'
        return f'{self.port} port [{self.terminations}]{samp}: {word} - {self.reason}'


def _lemma_hint(params: SystemParams, case: Case, sampling: Sampling | None) -> str:
    """Closed-form condition of the derivation, where one exists (continuous, no PD)."""
    if sampling is not None or case.port == 'friction':
        return ''
    if case.port == 'environment' and not isinstance(case.control, ControlOpen):
        return ''
    if case.port == 'control' and not isinstance(case.environment, EnvironmentLocked):
        return ''
    f_m = case.friction.f_m if isinstance(case.friction, FrictionViscous) else 0.0
    if f_m > 0.0:
        bound = (params.J_m - params.J_r) * params.omega_q
        if f_m < bound:
            return (f'; f_m = {f_m:.4g} N m s/rad < (J_m - J_r) omega_q = {bound:.4g} N m s/rad '
                    '(Lemma 4, eq. 17)')
        return ''
    if params.J_r < params.J_m:
        return (f'; J_r = {params.J_r:.4g} kg m^2 < J_m = {params.J_m:.4g} kg m^2 '
                '(Lemma 1, eq. 3)')
    return ''


def _re_z(num: np.ndarray, den: np.ndarray, Om: np.ndarray) -> np.ndarray:
    """Re[Z(j Omega)] for Z = num/den (descending in s)."""
    s = 1j * np.asarray(Om, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        return (np.polyval(num, s) / np.polyval(den, s)).real


def _omega(sampling: Sampling | None, Om: float) -> float:
    """Return w [rad/s] of Omega: Omega itself, or (2/T) atan(Omega T / 2) when sampled."""
    if sampling is None:
        return Om
    T = sampling.period
    return math.pi / T if math.isinf(Om) else 2.0 / T * math.atan(Om * T / 2.0)


def _minimum(num, den, d_inf: float, lam: np.ndarray,
             extra: Iterable[float]) -> tuple[float, float]:
    """Minimum of Re[Z(j Omega)] over Omega in [0, inf]: log grid, bounded refinement, limits."""
    mags = np.abs(lam[np.abs(lam) > 0.0])
    lo = math.log10(mags.min()) - 3.0 if mags.size else -3.0
    hi = math.log10(mags.max()) + 3.0 if mags.size else 3.0
    grid = np.concatenate([np.logspace(lo, hi, 400),
                           [g for g in extra if g > 0.0 and math.isfinite(g)]])
    grid.sort()
    vals = _re_z(num, den, grid)
    vals = np.where(np.isfinite(vals), vals, np.inf)
    # Refine: three passes of a vectorised grid around the minimum (cheaper than a scalar
    # optimiser here; relative resolution in w about 1e-6 after the third pass).
    for _ in range(3):
        i = int(np.argmin(vals))
        a = grid[max(i - 1, 0)]
        b = grid[min(i + 1, len(grid) - 1)]
        grid = np.geomspace(a, b, 101) if b > a else grid[i:i + 1]
        vals = _re_z(num, den, grid)
        vals = np.where(np.isfinite(vals), vals, np.inf)
    i = int(np.argmin(vals))
    best_om, best = float(grid[i]), float(vals[i])
    # The limits Omega = 0 and Omega -> infinity (direct feedthrough d_inf).
    at_zero = float(_re_z(num, den, np.array([0.0]))[0])
    if math.isfinite(at_zero) and at_zero <= best:
        best_om, best = 0.0, at_zero
    if d_inf < best:
        best_om, best = math.inf, float(d_inf)
    return best, best_om


@dataclass(frozen=True)
class _Decision:
    stable: bool
    reason: str  # why not stable ('' if stable)
    lam: np.ndarray  # all modes of the (continuous or bilinear) realisation
    seen: np.ndarray  # mode is a pole of the port
    num: np.ndarray
    den: np.ndarray
    pos: Positivity


def _decide(model: PortModel) -> _Decision:
    """Stability from the modes (with residues) and the exact sign test of Re[Z]."""
    lam, res, ok = model.modes
    if ok:
        rmax = float(np.max(np.abs(res))) if res.size else 0.0
        seen = np.abs(res) > _HIDDEN_RTOL * max(rmax, 1e-300)
    else:  # defective eigenvectors: count every mode as a port pole (conservative)
        seen = np.ones(lam.shape, dtype=bool)
    axis_tol = _AXIS_RTOL * max(float(np.max(np.abs(lam))) if lam.size else 1.0, 1.0)
    sampled = model.sampling is not None
    where = 'z' if sampled else 's'
    reason = ''
    for p, r, s in zip(lam, res, seen, strict=True):
        pz = _to_z(model.sampling, p)
        if p.real > axis_tol:
            kind = 'pole' if s else 'hidden mode'
            cond = f'|z| = {abs(pz):.6g} > 1' if sampled else 'Re > 0'
            reason = f'unstable: {kind} at {where} = {_format_pole(pz)} ({cond})'
            break
        if abs(p.real) <= axis_tol and s:
            dup = int(np.sum(np.abs(lam - p) <= 1e-6 * max(abs(p), 1.0))) > 1
            if (not ok) or dup or r.real <= 0.0 or abs(r.imag) > 1e-6 * abs(r):
                reason = (f'pole on the stability boundary at {where} = {_format_pole(pz)} '
                          'that is not simple with a real positive residue')
                break
    cnum, cden = model.exact_tf
    return _Decision(not reason, reason, lam, seen, cnum, cden, positivity(cnum, cden))


def _to_z(sampling: Sampling | None, p: complex) -> complex:
    """Pole of the bilinear form back to the z-plane (identity in continuous time)."""
    if sampling is None:
        return complex(p)
    h = sampling.period / 2.0
    return complex((1.0 + p * h) / (1.0 - p * h))


def _format_pole(c: complex) -> str:
    """Return a pole to 6 digits; a real one (imaginary part at rounding level) as a real."""
    return f'{c.real:.6g}' if abs(c.imag) <= 1e-12 * max(abs(c), 1.0) else f'{c:.6g}'


def check_port(model: PortModel, *, margin: bool = False) -> PortVerdict:
    """Return the passivity verdict of a port model (stability, exact sign, minimum, margin)."""
    dec = _decide(model)
    pos = dec.pos
    extra = [pos.negative_at] if pos.negative_at is not None else []
    min_re, om_min = _minimum(dec.num, dec.den, float(model.D[0, 0]), dec.lam, extra)
    if pos.identically_zero or (pos.nonnegative and min_re < 0.0):
        min_re = 0.0  # the exact test proves Re >= 0; a negative grid value is rounding
    unit = model.unit
    if not pos.nonnegative and min_re >= 0.0 and pos.negative_at is not None:
        # The exact test found a negative point that the grid missed: report that point.
        om_min = pos.negative_at
        min_re = float(_re_z(dec.num, dec.den, np.array([om_min]))[0])
    w_min = _omega(model.sampling, om_min)
    if not dec.stable:
        reason = dec.reason + _lemma_hint(model.params, model.case, model.sampling)
    elif not pos.nonnegative:
        reason = (f'Re[Z(jw)] = {min_re:.4g} {unit} < 0 at w = {w_min:.5g} rad/s'
                  + _lemma_hint(model.params, model.case, model.sampling))
    else:
        what = 'lossless, Re[Z(jw)] = 0' if pos.identically_zero else 'Re[Z(jw)] >= 0'
        reason = f'stable, {what} for all w (min {min_re:.4g} {unit} at w = {w_min:.5g} rad/s)'
    poles = tuple(_to_z(model.sampling, p) for p in dec.lam[dec.seen])
    hidden = tuple(_to_z(model.sampling, p) for p in dec.lam[~dec.seen])
    verdict = PortVerdict(model.case.port, model.case, model.sampling,
                          dec.stable and pos.nonnegative, dec.stable, min_re, w_min, reason,
                          poles, hidden, unit)
    if margin:
        verdict = replace(verdict, margin=jr_margin(model.params, model.case, model.sampling))
    return verdict


def is_passive(params: SystemParams, case: Case, sampling: Sampling | None = None) -> bool:
    """Return the exact passivity decision only (stability and sign), no minimum search."""
    dec = _decide(port_model(params, case, sampling))
    return dec.stable and dec.pos.nonnegative


def jr_margin(params: SystemParams, case: Case, sampling: Sampling | None = None, *,
              ratio_range: tuple[float, float] = (1e-3, 1e3), rtol: float = 1e-9) -> JrMargin:
    """Range of J_r keeping the port passive: log grid over J_r/J_m, then bisection.

    Every evaluation is the exact test. The first run of passive grid points is refined at
    both ends by bisection in log J_r to a relative width ``rtol``; in continuous time the
    run is unbounded above, in sampled-data form a large J_r omega_q T destabilises the loop.
    """
    lo_r, hi_r = ratio_range
    grid = np.logspace(math.log10(lo_r), math.log10(hi_r), 25)

    def ok(ratio: float) -> bool:
        return is_passive(replace(params, J_r=ratio * params.J_m), case, sampling)

    run = passing_run(ok, grid, rtol)
    searched = (lo_r * params.J_m, hi_r * params.J_m)
    method = 'log grid (4 per decade) + bisection on the exact test'
    if run is None:
        return JrMargin(None, None, searched, False, method)
    lo = searched[0] if run.low is None else run.low * params.J_m
    hi = None if run.high is None else run.high * params.J_m
    return JrMargin(lo, hi, searched, run.single, method)
