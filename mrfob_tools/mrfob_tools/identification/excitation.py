"""Excitation of the identification protocol: what the actuator is made to do, and why.

Physics (paper eq. 1): J_m theta'' = tau_m - tau_e - tau_frc(theta'). Measured are theta,
tau_e and the applied tau_m, so the friction seen at each instant is

    tau_frc = tau_m - tau_e - J_m theta''.

To map tau_frc(theta') over speeds and to see J_m, the actuator runs force-controlled against
a damper-like environment, J_e q'' + d_e q' = tau_e (k_e = 0: nothing pulls it back):

- at steady state q' = theta' and tau_e = d_e theta', so a force reference tau_ref held
  constant is a **constant-velocity plateau** theta' = tau_ref / d_e. The force loop is the
  paper's PD plus the MR-FOB with f_r = 0 (full friction compensation, eq. 2), which at steady
  state makes tau_e = tau_ref exactly whatever the friction (the observer's output equals
  tau_m - tau_e at constant speed), so the plateau speeds are set by tau_ref and d_e alone,
  without knowing the friction that is to be identified; the MR-FOB needs only an upper bound
  of J_m (J_r >= J_m, Lemma 1);
- plateaus at speeds spaced logarithmically from ``v_min`` to ``v_max`` cover the Stribeck
  region (eq. 21: g(v) falls from f_s to f_c over a few v_s) down to below v_s and the viscous
  region far above it (f_m), **in both directions** (all speeds at +v, then all at -v), so
  Coulomb friction is separated from an offset of the torque sensor. Each direction starts at
  the fastest speed and steps down: a slow plateau is then reached while moving, never from
  sticking (from rest the MR-FOB's integral action builds up the breakaway torque at a rate
  proportional to the small force error of a slow plateau, which would take most of it);
- the steps down, the two starts from rest and ``fast_cycles`` reversals between +-v_max and
  +-v_max / 3 are **reversals and accelerations** with J_m theta'' of the order of the
  friction itself, which make J_m observable;
- slow triangular reversals at +-``slow_v`` cross theta' = 0 slowly, so that the pre-sliding
  of a dynamic friction model (LuGre eq. 18: friction rises with displacement at slope
  sigma_0 over about g / sigma_0 rad) is traced over many samples.

The damper must dominate the friction's negative slope in the Stribeck region (about
0.86 (f_s - f_c) / v_s, 3.3 N m s/rad for Table I's validation column): the loop sees
(1 + P) d_e, so d_e = 1 N m s/rad (x 6 with P = 5) keeps every plateau stable, and tau_e stays
below d_e v_max = 2 N m. The reference is a table of points (:class:`ReferenceProfile` kind
``table``) that the reference node plays: on hardware the same table, the controller setting
and the environment (rendered by a virtual environment actuator as in the paper's test bed, or
a physical damper) run through the normal nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrfob_control.core.reference import ReferenceProfile
from mrfob_control.core.validation import quantity, validate_fields

__all__ = ['COMPRESSED', 'ExcitationParams', 'reference_profile', 'reference_table',
           'speed_levels']


@dataclass(frozen=True)
class ExcitationParams:
    """Shape of the identification excitation; defaults: the full protocol (about 40 s)."""

    d_e: float = quantity(1.0, 'N m s/rad', 'damping rendered by the environment', gt=0.0)
    J_e: float = quantity(1e-3, 'kg m^2', 'inertia rendered by the environment (small)',
                          gt=0.0)
    v_min: float = quantity(2e-3, 'rad/s', 'slowest plateau speed', gt=0.0)
    v_max: float = quantity(2.0, 'rad/s', 'fastest plateau speed', gt=0.0)
    n_levels: int = 14  # plateau speeds, log-spaced from v_min to v_max, each +v and -v
    hold: float = quantity(1.0, 's', 'duration of a plateau (settling and measurement)', gt=0.0)
    ramp: float = quantity(0.03, 's', 'duration of the ramp of tau_ref between plateaus',
                           gt=0.0)
    fast_cycles: int = 3  # reversal cycles +v_max, -v_max, +v_max / 3, -v_max / 3
    fast_hold: float = quantity(0.3, 's', 'hold between fast reversals', gt=0.0)
    slow_v: float = quantity(0.05, 'rad/s', 'speed amplitude of the slow reversals', gt=0.0)
    slow_period: float = quantity(4.0, 's', 'period of a slow triangular reversal cycle',
                                  gt=0.0)
    slow_cycles: int = 2  # slow reversal cycles at the end
    rest: float = quantity(0.5, 's', 'rest at tau_ref = 0 at the start and the end', ge=0.0)

    def __post_init__(self) -> None:
        """Validate ranges and counts (ValueError naming the field)."""
        validate_fields(self)
        if not self.v_max > self.v_min:
            msg = f'v_max = {self.v_max} rad/s must be > v_min = {self.v_min} rad/s'
            raise ValueError(msg)
        for name in ('n_levels', 'fast_cycles', 'slow_cycles'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                msg = f'{name} = {value!r} must be an integer >= 0'
                raise ValueError(msg)
        if self.n_levels < 2:
            msg = f'n_levels = {self.n_levels} must be >= 2'
            raise ValueError(msg)

    @property
    def duration(self) -> float:
        """Length of the protocol [s]."""
        return float(reference_table(self)[0][-1])


# A protocol short enough for tests through the nodes (about 17 s simulated).
COMPRESSED = ExcitationParams(n_levels=9, hold=0.6, fast_cycles=1, slow_cycles=1,
                              slow_period=3.0, rest=0.3)


def speed_levels(p: ExcitationParams) -> np.ndarray:
    """Return the plateau speeds [rad/s], log-spaced from v_min to v_max."""
    return np.geomspace(p.v_min, p.v_max, p.n_levels)


def reference_table(p: ExcitationParams) -> tuple[np.ndarray, np.ndarray]:
    """Return the (t [s], tau_ref [N m]) points of the protocol (piecewise linear).

    rest at 0; for each direction (+, then -) the speeds from the fastest down, each reached by
    a ramp of ``ramp`` and held ``hold``; ``fast_cycles`` of +-d_e v_max, +-d_e v_max / 3 held
    ``fast_hold``; ramp to 0; ``slow_cycles`` triangles 0 -> +d_e slow_v -> -d_e slow_v -> 0
    of ``slow_period``; rest at 0.
    """
    t, tau = [0.0], [0.0]

    def go(level: float, ramp: float, hold: float) -> None:
        t.append(t[-1] + ramp)
        tau.append(level)
        if hold > 0.0:
            t.append(t[-1] + hold)
            tau.append(level)

    if p.rest > 0.0:
        go(0.0, p.rest, 0.0)
    for sign in (1.0, -1.0):
        for v in speed_levels(p)[::-1]:
            go(sign * p.d_e * v, p.ramp, p.hold)
    for _ in range(p.fast_cycles):
        for v in (p.v_max, -p.v_max, p.v_max / 3.0, -p.v_max / 3.0):
            go(p.d_e * v, p.ramp, p.fast_hold)
    go(0.0, p.ramp, 0.0)
    quarter = p.slow_period / 4.0
    for _ in range(p.slow_cycles):
        go(p.d_e * p.slow_v, quarter, 0.0)
        go(-p.d_e * p.slow_v, 2.0 * quarter, 0.0)
        go(0.0, quarter, 0.0)
    if p.rest > 0.0:
        go(0.0, p.rest, 0.0)
    return np.asarray(t), np.asarray(tau)


def reference_profile(p: ExcitationParams) -> ReferenceProfile:
    """Return the protocol as a reference profile of kind ``table`` (what the node plays)."""
    t, tau = reference_table(p)
    return ReferenceProfile(kind='table', table_t=tuple(t), table_tau_ref=tuple(tau))
