"""Port model Z(s) or Z_d(z) and the exact sign test of Re[Z(j w)] (paper footnote 2).

The sign test and its rounding rule are derived in :mod:`mrfob_control.core.passivity`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import functools
import math

import numpy as np
from numpy.polynomial import polynomial as npoly

from .statespace import (
    _bilinear_to_continuous,
    _continuous_ss,
    _discrete_ss,
)
from .terminations import Case, Sampling, SystemParams

__all__ = ['PortModel', 'Positivity', 'port_model', 'positivity']

# Relative size below which a coefficient of p(x) is rounding residue (package docstring).
_COEF_RTOL = 1e-9


def _modes(A, B, C):
    """Eigenvalues of A and, for each, the residue of C (sI - A)^-1 B at it."""
    lam, V = np.linalg.eig(A)
    try:
        W = np.linalg.inv(V)
        res = (C @ V)[0] * (W @ B)[:, 0]
        ok = np.linalg.cond(V) < 1e10
    except np.linalg.LinAlgError:
        res, ok = np.full(lam.shape, np.nan + 0j), False
    return lam, res, ok


def ss2tf(A, B, C, D) -> tuple[np.ndarray, np.ndarray]:
    """Return (num, den) of a SISO state-space model: scipy.signal.ss2tf's algorithm.

    den = poly(A), num = poly(A - B C) + (D - 1) den, the same numpy operations as scipy's
    (tests/control/test_passivity.py checks equality). Written out because importing
    scipy.signal for this one function costs every controller process about a second of its
    start, most of the time of importing the controller node (``python -X importtime -c
    'import scipy.signal'`` shows it), and the passivity guard needs it at start-up.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    d = float(D[0, 0])
    if A.size == 0:
        return np.array([d]), np.ones(1)
    den = np.poly(A)
    return np.poly(A - np.dot(B[:, :1], C[:1, :])) + (d - 1) * den, den


def _clean_tf(A, B, C, D, lam):
    """Transfer function by :func:`ss2tf` with its rounding residue set to zero.

    ss2tf forms num = poly(A - B C) + (D - 1) poly(A) from eigenvalues, so a coefficient that is
    zero in exact arithmetic (e.g. Z(0) = 0 for the control port) comes out as roughly eps
    times the elementary symmetric function of the eigenvalue moduli. Coefficients below
    1e-9 of that size are zeroed; otherwise the sign test would read noise at w = 0.
    """
    num, den = ss2tf(A, B, C, D)
    num = np.array(num, dtype=float)
    den = np.array(den, dtype=float)
    d = float(D[0, 0])
    lam_n = np.linalg.eigvals(A - B @ C) if A.size else np.array([])
    s_den = np.poly(-np.abs(lam)) if lam.size else np.ones(1)
    s_num = (np.poly(-np.abs(lam_n)) if lam_n.size else np.ones(1)) + abs(d - 1.0) * s_den
    s_num = s_num + abs(d) * s_den
    num[np.abs(num) <= _COEF_RTOL * s_num] = 0.0
    den[np.abs(den) <= _COEF_RTOL * s_den] = 0.0
    return num, den


@dataclass(frozen=True)
class PortModel:
    """A port's transfer function Z(s) (continuous) or Z_d(z) (sampled) and its realisation.

    ``(A, B, C, D)`` is the continuous-time form the exact test works on: the system itself,
    or for a sampled port its bilinear image in s = j Omega (package docstring); ``Phi, Bd, Cd,
    Dd`` is the discrete model itself. ``num``/``den`` are descending coefficients in s, or in z
    when ``sampling`` is given.
    """

    params: SystemParams
    case: Case
    sampling: Sampling | None
    A: np.ndarray = field(repr=False)
    B: np.ndarray = field(repr=False)
    C: np.ndarray = field(repr=False)
    D: np.ndarray = field(repr=False)
    Phi: np.ndarray | None = field(default=None, repr=False)  # discrete state matrix
    Bd: np.ndarray | None = field(default=None, repr=False)
    Cd: np.ndarray | None = field(default=None, repr=False)
    Dd: np.ndarray | None = field(default=None, repr=False)
    state_names: tuple[str, ...] = ()

    @functools.cached_property
    def modes(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """Eigenvalues of A, residue of Z at each, and whether the eigenvectors are reliable."""
        return _modes(self.A, self.B, self.C)

    @functools.cached_property
    def exact_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) in s of the continuous (or bilinear) form, rounding residue removed."""
        return _clean_tf(self.A, self.B, self.C, self.D, self.modes[0])

    @functools.cached_property
    def _tf(self) -> tuple[np.ndarray, np.ndarray]:
        if self.sampling is None:
            return self.exact_tf
        return ss2tf(self.Phi, self.Bd, self.Cd, self.Dd)

    @property
    def num(self) -> np.ndarray:
        """Numerator of Z, descending powers of s (or z when sampled)."""
        return self._tf[0]

    @property
    def den(self) -> np.ndarray:
        """Denominator of Z, descending powers of s (or z when sampled)."""
        return self._tf[1]

    @property
    def unit(self) -> str:
        """Unit of Z."""
        return {'environment': 'N m s/rad', 'control': '1/s', 'friction': 'rad/(N m s)'}[
            self.case.port]

    def transfer_function(self):
        """Return Z as a python-control TransferFunction (discrete with dt = T if sampled)."""
        import control  # imported lazily: the runtime guard does not need it

        if self.sampling is None:
            return control.tf(self.num, self.den)
        return control.tf(self.num, self.den, self.sampling.period)

    def frequency_response(self, w: np.ndarray | float) -> np.ndarray:
        """Return Z(j w) or Z_d(e^{j w T}) at w [rad/s] from the (discrete) state model."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        if self.sampling is None:
            A, B, C, D, pts = self.A, self.B, self.C, self.D, 1j * w
        else:
            A, B, C, D = self.Phi, self.Bd, self.Cd, self.Dd
            pts = np.exp(1j * w * self.sampling.period)
        n = A.shape[0]
        out = np.empty(w.shape, dtype=complex)
        for i, p in enumerate(pts):
            out[i] = (C @ np.linalg.solve(p * np.eye(n) - A, B))[0, 0] + D[0, 0]
        return out


def port_model(params: SystemParams, case: Case, sampling: Sampling | None = None) -> PortModel:
    """Build the port of ``case`` from eqs. (1)-(2), continuous or sampled-data."""
    if sampling is None:
        A, B, C, D, names = _continuous_ss(params, case)
        return PortModel(params, case, None, A, B, C, D, state_names=names)
    dPhi, B, C, D, names = _discrete_ss(params, case, sampling)
    Phi = np.eye(dPhi.shape[0]) + dPhi
    A_c, B_c, C_c, D_c = _bilinear_to_continuous(dPhi, B, C, D, sampling.period)
    return PortModel(params, case, sampling, A_c, B_c, C_c, D_c, Phi, B, C, D,
                     state_names=names)


@dataclass(frozen=True)
class Positivity:
    """Exact sign test of Re[Z(j w)] on w >= 0 for Z = num/den (descending in s)."""

    nonnegative: bool  # Re[Z(j w)] >= 0 for all w >= 0 (decided from the roots of p)
    identically_zero: bool  # Re[Z(j w)] = 0 for all w (lossless)
    p: np.ndarray  # ascending coefficients of p(x), x = w^2 (cleaned)
    negative_at: float | None  # a w [rad/s] where Re < 0 when not nonnegative


def _even_odd(c_desc: np.ndarray):
    """Split P(j w) = E(w) + j O(w); return ascending coefficient arrays of E and O in w."""
    c = np.asarray(c_desc, dtype=float)[::-1]
    even = np.zeros(len(c))
    odd = np.zeros(len(c))
    for i, ci in enumerate(c):
        sign = -1.0 if (i // 2) % 2 else 1.0  # j^i = (+1, +j, -1, -j, ...)
        if i % 2 == 0:
            even[i] = sign * ci
        else:
            odd[i] = sign * ci
    return even, odd


def positivity(num: np.ndarray, den: np.ndarray) -> Positivity:
    """Decide Re[num(j w) conj(den(j w))] >= 0 for all real w exactly (polynomial in w^2)."""
    En, On = _even_odd(num)
    Ed, Od = _even_odd(den)
    # np.convolve, not numpy.polynomial.polymul: the latter trims trailing zeros, and the two
    # sums must keep aligned lengths.
    full = np.convolve(En, Ed) + np.convolve(On, Od)
    scale = np.convolve(abs(En), abs(Ed)) + np.convolve(abs(On), abs(Od))
    p = np.array(full[0::2], dtype=float)
    ps = np.array(scale[0::2], dtype=float)
    p[np.abs(p) <= _COEF_RTOL * ps] = 0.0
    if not np.any(p):
        return Positivity(True, True, p, None)
    nz = np.nonzero(p)[0]
    p_trim = p[:nz[-1] + 1]
    ps_trim = ps[:nz[-1] + 1]
    roots = npoly.polyroots(p_trim) if len(p_trim) > 1 else np.array([])
    tol_im = 1e-7
    real = sorted(r.real for r in roots
                  if abs(r.imag) <= tol_im * max(1.0, abs(r)) and r.real > 0.0)
    # Test points: x = 0, between consecutive non-negative roots, beyond the largest root.
    pts = [0.0]
    edges = [0.0, *real]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if hi > lo:
            pts.append(math.sqrt(lo * hi) if lo > 0.0 else 0.5 * hi)
    pts.append(2.0 * edges[-1] + 1.0 if edges[-1] > 0.0 else 1.0)
    if not real:
        pts.append(1e6)
    for x in pts:
        val = npoly.polyval(x, p_trim)
        noise = _COEF_RTOL * npoly.polyval(x, ps_trim)
        if val < -noise:
            return Positivity(False, False, p, math.sqrt(x))
    # Sign at infinity (leading coefficient) and at 0 for completeness.
    if p_trim[-1] < 0.0:
        return Positivity(False, False, p, math.sqrt(pts[-1]))
    return Positivity(True, False, p, None)
