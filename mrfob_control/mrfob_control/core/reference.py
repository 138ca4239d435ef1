"""Torque reference profiles tau_ref(t) used by the paper's scenarios.

Profiles (all torques in N m, frequencies in Hz, times in s):

- ``constant``: tau_ref = offset
- ``step``:     tau_ref = offset + amplitude * [t >= t_step]
- ``square``:   tau_ref = offset + amplitude * sgn(sin(2 pi f t))   (Fig. 7: 0.6 + 0.2 sgn(...))
- ``sine``:     tau_ref = offset + amplitude * sin(2 pi f t)         (Fig. 5)
- ``chirp``:    tau_ref = offset + amplitude * sin(2 pi (f0 t + (f1 - f0) t^2 / (2 t_end)))
  a linear sweep whose instantaneous frequency is f0 at t = 0 and f1 at t = t_end (Fig. 4).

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

__all__ = ['KINDS', 'ReferenceProfile', 'evaluate']

KINDS = ('constant', 'step', 'square', 'sine', 'chirp')


@dataclass(frozen=True)
class ReferenceProfile:
    """Parameters of one torque reference profile; validated on construction."""

    kind: str = 'constant'  # one of KINDS
    offset: float = 0.0  # constant part of tau_ref [N m]
    amplitude: float = 0.0  # amplitude of the varying part [N m]
    frequency: float = 0.0  # square/sine frequency, chirp start frequency f0 [Hz]
    frequency_end: float = 0.0  # chirp frequency f1 reached at t_end [Hz]
    t_end: float = 0.0  # chirp: time at which frequency_end is reached [s]
    t_step: float = 0.0  # step: time of the step [s]

    def __post_init__(self) -> None:
        """Reject unknown kinds and values the profile cannot use, naming the field."""
        if self.kind not in KINDS:
            msg = f'kind {self.kind!r} is not one of {", ".join(KINDS)}'
            raise ValueError(msg)
        for f in fields(self):
            if f.name == 'kind':
                continue
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                msg = f'{f.name} must be a number, got {value!r}'
                raise ValueError(msg)
            if not math.isfinite(value):
                msg = f'{f.name} = {value} is not finite'
                raise ValueError(msg)
        for name in ('frequency', 'frequency_end', 't_end', 't_step'):
            if getattr(self, name) < 0.0:
                msg = f'{name} = {getattr(self, name)} must be >= 0'
                raise ValueError(msg)
        if self.kind == 'chirp' and self.t_end <= 0.0:
            msg = f'chirp needs t_end > 0 s, got t_end = {self.t_end}'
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
    else:  # chirp; kind is validated on construction
        f0, f1 = profile.frequency, profile.frequency_end
        phase = f0 * t_arr + (f1 - f0) * t_arr**2 / (2.0 * profile.t_end)
        varying = np.sin(two_pi * phase)
    tau_ref = profile.offset + profile.amplitude * varying
    if tau_ref.ndim == 0:
        return float(tau_ref)
    return tau_ref
