"""Torque reference profiles tau_ref(t) used by the paper's scenarios.

Profiles (all torques in N m, frequencies in Hz, times in s):

- ``constant``: tau_ref = offset
- ``step``:     tau_ref = offset + amplitude * [t >= t_step]
- ``square``:   tau_ref = offset + amplitude * sgn(sin(2 pi f t))   (Fig. 7: 0.6 + 0.2 sgn(...))
- ``sine``:     tau_ref = offset + amplitude * sin(2 pi f t)         (Fig. 5)
- ``chirp``:    tau_ref = offset + amplitude * sin(2 pi (f0 t + (f1 - f0) t^2 / (2 t_end)))
  a linear sweep whose instantaneous frequency is f0 at t = 0 and f1 at t = t_end (Fig. 4).
- ``table``:    tau_ref = offset + interp(t; table_t, table_tau_ref), the piecewise-linear
  interpolation of the points (table_t[i] [s], table_tau_ref[i] [N m]), held at the first and
  last value outside the table (an excitation protocol such as the identification staircase; a
  step is a ramp between two close points).

:func:`evaluate` is vectorised over ``t`` so that offline runs precompute the whole reference
at the controller ticks, and the reference node calls it once per tick: both paths share one
definition.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
import math
from typing import Any

import numpy as np

from mrfob_control.core.validation import choice, quantity, validate_fields

__all__ = ['KINDS', 'PIECEWISE_CONSTANT', 'ReferenceProfile', 'evaluate', 'next_change']

KINDS = ('constant', 'step', 'square', 'sine', 'chirp', 'table')
PIECEWISE_CONSTANT = ('constant', 'step', 'square')  # tau_ref changes only at instants


@dataclass(frozen=True)
class ReferenceProfile:
    """Parameters of one torque reference profile; validated on construction."""

    kind: str = choice('constant', KINDS, 'reference profile kind')
    offset: float = quantity(0.0, 'N m', 'constant part of tau_ref')
    amplitude: float = quantity(0.0, 'N m', 'amplitude of the varying part of tau_ref')
    frequency: float = quantity(0.0, 'Hz', 'square/sine frequency, chirp start frequency f0',
                                ge=0.0)
    frequency_end: float = quantity(0.0, 'Hz', 'chirp frequency f1 reached at t_end', ge=0.0)
    t_end: float = quantity(0.0, 's', 'chirp: time at which frequency_end is reached', ge=0.0)
    t_step: float = quantity(0.0, 's', 'step: time of the step', ge=0.0)
    table_t: tuple[float, ...] = ()  # table: sample times [s], >= 0, strictly increasing
    table_tau_ref: tuple[float, ...] = ()  # table: tau_ref at table_t [N m], finite

    def __post_init__(self) -> None:
        """Reject unknown kinds and values the profile cannot use, naming the field."""
        validate_fields(self)
        if self.kind == 'chirp' and self.t_end <= 0.0:
            msg = f'chirp needs t_end > 0 s, got t_end = {self.t_end}'
            raise ValueError(msg)
        for name in ('table_t', 'table_tau_ref'):
            object.__setattr__(self, name, _float_tuple(name, getattr(self, name)))
        t, tau = self.table_t, self.table_tau_ref
        if len(t) != len(tau):
            msg = f'table_t has {len(t)} entries but table_tau_ref has {len(tau)}'
            raise ValueError(msg)
        if t and t[0] < 0.0:
            msg = f'table_t[0] = {t[0]} s must be >= 0'
            raise ValueError(msg)
        bad = next((i for i in range(1, len(t)) if not t[i] > t[i - 1]), None)
        if bad is not None:
            msg = f'table_t must increase strictly: table_t[{bad}] = {t[bad]} s after {t[bad - 1]}'
            raise ValueError(msg)
        if self.kind == 'table' and not t:
            msg = 'table needs at least one point (table_t, table_tau_ref)'
            raise ValueError(msg)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ReferenceProfile:
        """Build a profile from a mapping (e.g. a scenario YAML block); unknown keys are errors."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            msg = f'unknown reference field(s): {", ".join(unknown)}'
            raise ValueError(msg)
        values = {k: (float(v) if k != 'kind' and isinstance(v, int) else v)
                  for k, v in data.items()}
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """Return the profile as a plain dict (inverse of :meth:`from_dict`)."""
        return asdict(self)


def _float_tuple(name: str, values: Any) -> tuple[float, ...]:
    """Return ``values`` (None: empty) as a tuple of finite floats, else raise naming ``name``."""
    if values is None:
        return ()
    if isinstance(values, (str, bytes)) or not hasattr(values, '__iter__'):
        msg = f'{name} must be a list of numbers, got {values!r}'
        raise ValueError(msg)
    out = []
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                or not math.isfinite(v):
            msg = f'{name}[{i}] = {v!r} must be a finite number'
            raise ValueError(msg)
        out.append(float(v))
    return tuple(out)


def evaluate(profile: ReferenceProfile, t: float | np.ndarray) -> float | np.ndarray:
    """Return tau_ref [N m] at time(s) ``t`` [s]; a float for a scalar ``t``, else an array."""
    t_arr = np.asarray(t, dtype=float)
    two_pi = 2.0 * math.pi
    if profile.kind == 'constant':
        varying = np.zeros_like(t_arr)
    elif profile.kind == 'step':
        varying = (t_arr >= profile.t_step).astype(float)
    elif profile.kind == 'square':
        varying = np.sign(np.sin(two_pi * profile.frequency * t_arr))
    elif profile.kind == 'sine':
        varying = np.sin(two_pi * profile.frequency * t_arr)
    elif profile.kind == 'table':
        tau_ref = profile.offset + np.interp(t_arr, profile.table_t, profile.table_tau_ref)
        return float(tau_ref) if tau_ref.ndim == 0 else tau_ref
    else:  # chirp; kind is validated on construction
        f0, f1 = profile.frequency, profile.frequency_end
        phase = f0 * t_arr + (f1 - f0) * t_arr**2 / (2.0 * profile.t_end)
        varying = np.sin(two_pi * phase)
    tau_ref = profile.offset + profile.amplitude * varying
    if tau_ref.ndim == 0:
        return float(tau_ref)
    return tau_ref


def next_change(profile: ReferenceProfile, t: float) -> float | None:
    """Return the first time > t [s] at which a piecewise-constant profile changes.

    inf when it never changes again; None for the continuous profiles (sine, chirp), which
    change all the time (and for a table, piecewise linear). Lets a real-time publisher
    send tau_ref exactly when it changes
    instead of at a fixed rate.
    """
    if profile.kind not in PIECEWISE_CONSTANT:
        return None
    if profile.kind == 'step':
        return profile.t_step if t < profile.t_step else math.inf
    if profile.kind == 'square' and profile.frequency > 0.0 and profile.amplitude != 0.0:
        half = 0.5 / profile.frequency  # sgn(sin(2 pi f t)) flips every half period
        return (math.floor(t / half) + 1) * half
    return math.inf
