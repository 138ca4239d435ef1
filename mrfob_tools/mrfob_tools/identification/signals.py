"""From measured samples to the regression data of eq. (1): theta', theta'', tau_m - tau_e.

    F(t) = tau_m - tau_e = J_m theta'' + tau_frc(theta')                        (eq. 1)

theta'' is not measured: it comes from a smoothing differentiator, the Savitzky-Golay filter
(local least-squares cubic over a window of ``window`` s, ``scipy.signal.savgol_coeffs``). Its
second-derivative kernel c2 is exactly a smoothing kernel K applied to the second difference,
c2 * theta = K * (theta[k+1] - 2 theta[k] + theta[k-1]) / T^2, with K = c2 deconvolved by the
second difference (``scipy.signal.deconvolve``): a smooth, positive bump of unit sum, tapered to
zero at its ends. The same K then smooths everything else:

- theta'' = K * D2 theta (the Savitzky-Golay second derivative) and theta' = K * D theta from
  theta (``velocity='theta'``), or theta'' = K * D theta' and theta' = K * theta' from the
  recorded theta' (default; D: central difference, D2: second difference);
- F = K * (tau_m - tau_e), with tau_m around each sample as the mean of the periods before and
  after it (:attr:`ActuatorRecord.tau_m_at_samples`).

Under a zero-order-hold torque D theta' and D2 theta are exact averages of theta'' over the two
periods around a sample, whose applied torque is that same mean: so the linear part of eq. (1)
holds for the filtered signals as for the raw ones (filtering both sides alike keeps the
regression consistent; only the nonlinear friction near a reversal is smeared, and those
samples are left out below). The -3 dB cut-off of K is computed from its frequency response
(:attr:`Signals.cutoff_hz`; 8.5 Hz for the default 0.08 s at 2 kHz): below it lie the speed
plateaus and the force loop's transients, above it the sensor noise.

Sample masks:

- ``moving``: |theta'| >= v_min and no change of its sign over the whole filter window (a
  fast reversal can cross +-v_min between two samples), and no excluded sample
  (saturated, command timeout, environment lost) in it: where the static friction models
  (eq. 21 and its special cases) apply. v_min is at least 2.5 times the noise of the filtered
  theta' (estimated from the data), so that the sign of theta' is known;
- ``valid``: no excluded sample in the window (used by the LuGre model, eq. 18, which also
  describes pre-sliding at low speed).

Samples are decimated to one per ``window / 8`` for the fits (neighbours within a window are
strongly correlated anyway; the standard errors account for the correlation that remains).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy import signal

from mrfob_tools.identification.errors import IdentificationError
from mrfob_tools.identification.record import ActuatorRecord

__all__ = ['DEFAULT_V_MIN', 'DEFAULT_WINDOW', 'Signals', 'cutoff_hz', 'prepare',
           'smoothing_kernel']

DEFAULT_WINDOW = 0.08  # Savitzky-Golay window [s]
DEFAULT_V_MIN = 1.5e-3  # slowest speed the static models are fitted at [rad/s]
POLYORDER = 3  # local cubic
VELOCITIES = ('theta_dot', 'theta')


@dataclass(frozen=True)
class Signals:
    """Regression data of one record at the full sample rate (masks select the samples)."""

    source: str
    t: np.ndarray  # [s]
    v: np.ndarray  # filtered theta' [rad/s]
    a: np.ndarray  # filtered theta'' [rad/s^2]
    F: np.ndarray  # filtered tau_m - tau_e [N m]
    moving: np.ndarray  # bool: static models apply (see module docstring)
    valid: np.ndarray  # bool: nothing excluded in the window
    fit: np.ndarray  # bool: decimated sample used in the fits (subset of valid)
    period: float  # T [s]
    kernel: np.ndarray  # smoothing kernel K (odd length, unit sum)
    cutoff_hz: float  # -3 dB cut-off of K [Hz]
    sigma_v: float  # noise (std) of the filtered theta' [rad/s]
    sigma_a: float  # noise (std) of the filtered theta'' [rad/s^2]
    v_min: float  # speed threshold of ``moving`` [rad/s]
    velocity: str  # 'theta_dot' or 'theta'
    fit_step: int = 1  # samples between two fit samples

    @property
    def half(self) -> int:
        """Half length of the kernel [samples]."""
        return self.kernel.size // 2

    def smooth_at(self, x: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Return K * x at the samples ``idx`` (at least ``half`` from either end)."""
        windows = np.lib.stride_tricks.sliding_window_view(x, self.kernel.size)
        return windows[idx - self.half] @ self.kernel[::-1]


def smoothing_kernel(window: int, period: float) -> np.ndarray:
    """Return K: the Savitzky-Golay cubic second-derivative kernel over the second difference.

    ``window`` [samples] odd; K has window - 2 taps and unit sum (see the module docstring).
    """
    c2 = signal.savgol_coeffs(window, POLYORDER, deriv=2, delta=period, use='conv')
    K, rest = signal.deconvolve(c2, np.array([1.0, -2.0, 1.0]) / period**2)
    if np.max(np.abs(rest)) > 1e-6 * np.max(np.abs(c2)):  # c2 is exact for quadratics
        msg = 'Savitzky-Golay kernel is not divisible by the second difference'
        raise ArithmeticError(msg)
    return K / np.sum(K)


def cutoff_hz(kernel: np.ndarray, period: float) -> float:
    """Return the -3 dB frequency [Hz] of a smoothing kernel."""
    f, h = signal.freqz(kernel, worN=16384, fs=1.0 / period)
    below = np.flatnonzero(np.abs(h) < 1.0 / math.sqrt(2.0))
    return float(f[below[0]]) if below.size else float('nan')


def _d1(x: np.ndarray, T: float) -> np.ndarray:
    """Central difference (x[k+1] - x[k-1]) / (2 T); one-sided at the ends."""
    return np.gradient(x, T)


def _d2(x: np.ndarray, T: float) -> np.ndarray:
    """Second difference (x[k+1] - 2 x[k] + x[k-1]) / T^2; repeated at the ends."""
    out = np.empty_like(x)
    out[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / T**2
    out[0], out[-1] = out[1], out[-2]
    return out


def _noise_std(x: np.ndarray, K: np.ndarray) -> float:
    """Std of the white noise on ``x``, from the residual x - K * x (MAD, robust).

    White noise of std s leaves a residual of std s ||delta - K||; motion in the signal (slow
    compared with the kernel) hardly enters.
    """
    resid = x - np.convolve(x, K, mode='same')
    h = K.size // 2
    resid = resid[h:-h] if resid.size > 2 * h else resid
    r = -K.copy()
    r[h] += 1.0
    mad = float(np.median(np.abs(resid - np.median(resid))))
    return 1.4826 * mad / float(np.linalg.norm(r))


def _dilate(mask: np.ndarray, half: int) -> np.ndarray:
    """Return mask | (mask shifted by up to +-half samples)."""
    if half <= 0 or not mask.any():
        return mask.copy()
    kernel = np.ones(2 * half + 1)
    return np.convolve(mask.astype(float), kernel, mode='same') > 0.5


def prepare(record: ActuatorRecord, *, window: float = DEFAULT_WINDOW,
            v_min: float = DEFAULT_V_MIN, velocity: str = 'theta_dot') -> Signals:
    """Filter a record into regression data (see the module docstring).

    ``window`` [s] of the Savitzky-Golay filter, ``v_min`` [rad/s] the smallest speed for the
    static models, ``velocity`` the measured signal theta' and theta'' come from.
    """
    if velocity not in VELOCITIES:
        msg = f'velocity {velocity!r} is not one of {", ".join(VELOCITIES)}'
        raise IdentificationError(msg)
    T = record.period
    n = record.t.size
    if not (math.isfinite(window) and window > 0.0):
        msg = f'filter window {window} s must be > 0'
        raise IdentificationError(msg)
    w = int(round(window / T)) | 1  # odd
    if w < POLYORDER + 4:
        msg = f'filter window {window} s is shorter than {POLYORDER + 4} samples of {T:g} s'
        raise IdentificationError(msg)
    if n < 3 * w:
        msg = (f'{record.source}: {record.duration:.3g} s recorded, too short for a filter '
               f'window of {window:g} s (need at least {3 * w * T:.3g} s)')
        raise IdentificationError(msg)
    K = smoothing_kernel(w, T)

    def smooth(x):
        return np.convolve(x, K, mode='same')

    d = np.array([1.0, 0.0, -1.0]) / (2.0 * T)
    if velocity == 'theta_dot':
        x = record.theta_dot
        v, a = smooth(x), smooth(_d1(x, T))
        gain_v, gain_a = K, np.convolve(K, d)
    else:
        x = record.theta
        v, a = smooth(_d1(x, T)), smooth(_d2(x, T))
        gain_v = np.convolve(K, d)
        gain_a = np.convolve(K, np.array([1.0, -2.0, 1.0]) / T**2)
    F = smooth(record.tau_m_at_samples - record.tau_e)
    s = _noise_std(x, K)
    sigma_v, sigma_a = s * float(np.linalg.norm(gain_v)), s * float(np.linalg.norm(gain_a))
    v_used = max(float(v_min), 2.5 * sigma_v)
    half = K.size // 2 + 1
    valid = ~_dilate(record.excluded, half)
    slow = np.abs(v) < v_used
    slow[:-1] |= np.signbit(v[:-1]) != np.signbit(v[1:])  # a fast reversal between samples
    moving = valid & ~_dilate(slow, half)
    step = max(1, w // 8)
    fit = np.zeros(n, dtype=bool)
    fit[half:n - half:step] = True  # the filter's edges (zero padding) left out
    fit &= valid
    return Signals(source=record.source, t=record.t, v=v, a=a, F=F, moving=moving,
                   valid=valid, fit=fit, period=T, kernel=K, cutoff_hz=cutoff_hz(K, T),
                   sigma_v=sigma_v, sigma_a=sigma_a, v_min=v_used, velocity=velocity,
                   fit_step=step)
