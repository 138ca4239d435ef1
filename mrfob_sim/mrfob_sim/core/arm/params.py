"""Parameters of the SEA arm: per joint actuator and friction, the surface, the integration.

Every joint is the paper's actuator, eq. (1): :class:`~mrfob_sim.core.actuator.ActuatorParams`
(J_m, k, tau_max; defaults Table I) and a friction model of
:mod:`mrfob_control.core.friction` (default: eq. (21) with Table I's validation column, the
friction of the paper's Fig. 7). The values are declared once, on those classes' fields; the
arm only adds what the arm has: the contact pose, the surface and the RK4 step.

The surface is the plane through the end effector at :attr:`ArmParams.contact_pose`, tilted
by ``surface_tilt`` about the world x axis (so that the base joint, whose axis is vertical,
carries part of the contact force too) and moved ``surface_offset`` along its normal. Its
stiffness and damping follow a :class:`SurfaceSchedule` (the paper's soft-to-stiff switch of
Fig. 7).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field, MISSING
import math

from mrfob_control.core.friction import (
    CoulombFriction,
    LuGreFriction,
    NoFriction,
    StribeckFriction,
    ViscousFriction,
)
from mrfob_control.core.validation import (
    quantity,
    require_entries,
    require_finite,
    validate_fields,
)
from mrfob_sim.core.actuator import ActuatorParams

__all__ = [
    'ARM_JOINTS',
    'CONTACT_POSE',
    'DEFAULT_H',
    'ArmParams',
    'SurfaceParams',
    'SurfaceSchedule',
    'critical_damping',
]

ARM_JOINTS = ('joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6')
# Link angles q [rad] at which the end effector touches the surface: a pose where every joint
# carries a share of a normal force (at 10 N: 1.1, 3.9, 0.9, 0.9, 1.4, 0.3 N m) and the
# Jacobian is well conditioned (condition number 9).
CONTACT_POSE = (-0.28, -0.35, 1.56, -1.07, 1.16, -0.58)
# RK4 step [s]: 2 steps per 2 kHz period; energy drift and cost: benchmarks/bench_arm.py.
DEFAULT_H = 2.5e-4
# Motor torque limit of the arm's joints [N m]: a few times the largest static torque.
DEFAULT_TAU_MAX = 30.0

_FRICTIONS = (NoFriction, ViscousFriction, CoulombFriction, StribeckFriction, LuGreFriction)


@dataclass(frozen=True)
class SurfaceParams:
    """The surface's penalty law along its normal: F = max(0, -k_e delta - d_e delta_dot)."""

    k_e: float = quantity(MISSING, 'N/m', 'surface stiffness k_e', ge=0.0)
    d_e: float = quantity(0.0, 'N s/m', 'surface damping d_e', ge=0.0)

    def __post_init__(self) -> None:
        """Validate: k_e, d_e finite and >= 0."""
        validate_fields(self)


def critical_damping(k_e: float, mass: float, zeta: float = 1.0) -> float:
    """Return d_e = 2 zeta sqrt(k_e m) [N s/m] for stiffness k_e [N/m] on a mass m [kg]."""
    return 2.0 * zeta * math.sqrt(k_e * mass)


@dataclass(frozen=True)
class SurfaceSchedule:
    """Surface parameters switched at given times; ``times[0]`` must be 0 [s]."""

    times: tuple[float, ...]
    params: tuple[SurfaceParams, ...]

    def __post_init__(self) -> None:
        """Validate: one time per surface, times[0] = 0, strictly increasing finite times."""
        if len(self.times) != len(self.params) or not self.times:
            msg = f'need one time per surface, got {len(self.times)} times for ' \
                  f'{len(self.params)} surfaces'
            raise ValueError(msg)
        for t in self.times:
            require_finite('surface switch time', t)
        if self.times[0] != 0.0:
            msg = f'the first surface must start at t = 0 s, not {self.times[0]}'
            raise ValueError(msg)
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            msg = f'surface switch times must increase strictly: {self.times}'
            raise ValueError(msg)
        require_entries('surface schedule', self.params, SurfaceParams)

    @classmethod
    def constant(cls, params: SurfaceParams) -> SurfaceSchedule:
        """Return a schedule with a single surface."""
        return cls((0.0,), (params,))

    def index_at(self, t: float) -> int:
        """Return the index of the surface in effect at time ``t`` [s]."""
        return max(bisect.bisect_right(self.times, t) - 1, 0)


def _six(value) -> tuple:
    return tuple(value for _ in ARM_JOINTS)


@dataclass(frozen=True)
class ArmParams:
    """The arm plant's parameters (one entry per joint of :data:`ARM_JOINTS` where a tuple)."""

    actuators: tuple[ActuatorParams, ...] = field(
        default_factory=lambda: _six(ActuatorParams(tau_max=DEFAULT_TAU_MAX)))
    frictions: tuple = field(default_factory=lambda: _six(StribeckFriction()))
    contact_pose: tuple[float, ...] = CONTACT_POSE  # link angles q at contact [rad]
    surface_tilt: float = quantity(math.radians(20.0), 'rad', 'tilt of the surface normal '
                                   'about the world x axis', ge=-math.pi / 2, le=math.pi / 2)
    surface_offset: float = quantity(0.0, 'm', 'surface plane moved along its normal from the '
                                     'end effector at contact_pose (> 0: the arm starts '
                                     'pressed in)', ge=-1.0, le=1.0)
    h: float = quantity(DEFAULT_H, 's', 'RK4 step of the arm', gt=0.0, le=1e-2)

    def __post_init__(self) -> None:
        """Validate counts and types (ValueError naming the field)."""
        validate_fields(self)
        n = len(ARM_JOINTS)
        object.__setattr__(self, 'actuators', tuple(self.actuators))
        object.__setattr__(self, 'frictions', tuple(self.frictions))
        object.__setattr__(self, 'contact_pose', tuple(float(x) for x in self.contact_pose))
        for name in ('actuators', 'frictions', 'contact_pose'):
            if len(getattr(self, name)) != n:
                msg = f'{name} needs one entry per joint ({n}), got {len(getattr(self, name))}'
                raise ValueError(msg)
        require_entries('actuators', self.actuators, ActuatorParams)
        require_entries('frictions', self.frictions, _FRICTIONS,
                        'friction models of mrfob_control.core.friction')
        for i, x in enumerate(self.contact_pose):
            require_finite(f'contact_pose[{i}]', x)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(ARM_JOINTS)
