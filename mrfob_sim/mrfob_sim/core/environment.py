"""Linear passive environment J_e q_ddot + d_e q_dot + k_e q = tau_e (paper Section IV).

The damping is given directly (d_e [N m s/rad]) or as a damping ratio zeta [-] with
d_e = 2 zeta sqrt(k_e J_e); the paper's "critically damped" is zeta = 1. An
:class:`EnvironmentSchedule` switches parameters at given times (the paper's soft-to-stiff
change at 15 s); the state (q, q_dot) is continuous across a switch.
"""

from __future__ import annotations

import bisect
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, MISSING
import math
from typing import Any

from numba import njit
import numpy as np

from mrfob_control.core.validation import quantity, require_finite, validate_fields

__all__ = ['EnvironmentParams', 'EnvironmentSchedule', 'environment_derivative']


@dataclass(frozen=True)
class EnvironmentParams:
    """One environment: inertia J_e, damping d_e (or ratio zeta), stiffness k_e."""

    J_e: float = quantity(MISSING, 'kg m^2', 'environment inertia J_e', gt=0.0)
    k_e: float = quantity(MISSING, 'N m/rad', 'environment stiffness k_e', ge=0.0)
    d_e: float | None = quantity(None, 'N m s/rad', 'environment damping d_e', ge=0.0)
    zeta: float | None = quantity(None, '-', 'environment damping ratio zeta, d_e = 2 zeta '
                                  'sqrt(k_e J_e) (1 = critically damped)', ge=0.0)

    def __post_init__(self) -> None:
        """Validate: J_e > 0, k_e >= 0; at most one of d_e >= 0 / zeta >= 0 (none means 0)."""
        validate_fields(self)
        if self.d_e is not None and self.zeta is not None:
            msg = f'give d_e or zeta, not both (d_e = {self.d_e}, zeta = {self.zeta})'
            raise ValueError(msg)

    @property
    def damping(self) -> float:
        """Return d_e [N m s/rad] (from zeta if given that way; 0 if neither is given)."""
        if self.zeta is not None:
            return 2.0 * self.zeta * math.sqrt(self.k_e * self.J_e)
        return 0.0 if self.d_e is None else float(self.d_e)

    def as_array(self) -> np.ndarray:
        """Return the kernel parameter vector [J_e, d_e, k_e]."""
        return np.array([self.J_e, self.damping, self.k_e], dtype=float)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EnvironmentParams:
        """Build from a mapping with keys J_e, k_e and d_e or zeta (unknown keys are errors)."""
        known = {'J_e', 'k_e', 'd_e', 'zeta'}
        unknown = sorted(set(data) - known)
        if unknown:
            msg = f'unknown environment field(s): {", ".join(unknown)}'
            raise ValueError(msg)
        return cls(**{k: (None if v is None else float(v)) for k, v in data.items()})


@dataclass(frozen=True)
class EnvironmentSchedule:
    """Environment parameters switched at given times; ``times[0]`` must be 0.

    ``times`` [s] strictly increasing; ``params[i]`` applies from ``times[i]`` on.
    """

    times: tuple[float, ...]
    params: tuple[EnvironmentParams, ...]

    def __post_init__(self) -> None:
        """Validate: same lengths, times[0] = 0, strictly increasing finite times."""
        if len(self.times) != len(self.params) or not self.times:
            msg = f'need one time per environment, got {len(self.times)} times for ' \
                  f'{len(self.params)} environments'
            raise ValueError(msg)
        for t in self.times:
            require_finite('environment switch time', t)
        if self.times[0] != 0.0:
            msg = f'the first environment must start at t = 0 s, not {self.times[0]}'
            raise ValueError(msg)
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            msg = f'environment switch times must increase strictly: {self.times}'
            raise ValueError(msg)

    @classmethod
    def constant(cls, params: EnvironmentParams) -> EnvironmentSchedule:
        """Return a schedule with a single environment."""
        return cls((0.0,), (params,))

    @classmethod
    def from_list(cls, items: Sequence[Mapping[str, Any]]) -> EnvironmentSchedule:
        """Build from a list of mappings each with key ``t`` [s] plus EnvironmentParams keys."""
        times, params = [], []
        for item in items:
            d = dict(item)
            times.append(float(d.pop('t', 0.0)))
            params.append(EnvironmentParams.from_dict(d))
        return cls(tuple(times), tuple(params))

    def index_at(self, t: float) -> int:
        """Return the index of the environment in effect at time ``t`` [s]."""
        return bisect.bisect_right(self.times, t) - 1  # as searchsorted(side='right')

    def at(self, t: float) -> EnvironmentParams:
        """Return the environment in effect at time ``t`` [s]."""
        return self.params[max(self.index_at(t), 0)]

    def as_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Return (times [s], parameters (n, 3) as [J_e, d_e, k_e]) for the kernels."""
        return (np.asarray(self.times, dtype=float),
                np.ascontiguousarray(np.stack([p.as_array() for p in self.params])))


@njit(cache=True)
def environment_derivative(q, q_dot, tau_e, J_e, d_e, k_e):
    """Return q_ddot = (tau_e - d_e q_dot - k_e q) / J_e [rad/s^2]."""
    return (tau_e - d_e * q_dot - k_e * q) / J_e
