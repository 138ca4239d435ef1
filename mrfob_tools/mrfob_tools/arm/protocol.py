"""The arm experiment's protocol: force steps and a sine, on a soft then a stiff surface.

The paper's Fig. 7 protocol carried over to the arm. Each surface gets one window of
``window`` seconds: the push F_d [N] steps through ``step_levels`` (``step_duration`` each),
then follows F_d = sine_offset - sine_amplitude cos(2 pi f (t - t_sine)) (continuous with the
last step at sine_offset - sine_amplitude; a slow sine, where the paper's Fig. 5 shows
friction at its worst). The surface is soft in the first window and stiff in the second
(Fig. 7: a low- then a high-impedance environment), both critically damped on the link side's
inertia along the normal (:func:`~mrfob_sim.core.arm.outer_loop.normal_mass`, 0.125 kg at the
contact pose), the rendering rule the one-joint experiment uses.

Controllers: PD, PD + model-based, PD + DOB (J_n = J_m), PD + MR-FOB f_r = 0 and
PD + MR-FOB f_r = f_m, one set of parameters per joint, the paper's values (Table I: P = 5,
D = 0.1, omega_q = 2 pi 20 rad/s, J_r = 1.1 J_m) at every joint: the six actuators are
Table I actuators.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import functools

import numpy as np

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.table_i import J_R_OVER_J_M, TABLE_I
from mrfob_control.core.validation import quantity, validate_fields
from mrfob_sim.core.arm import ArmParams, critical_damping, SurfaceParams, SurfaceSchedule
from mrfob_sim.core.arm.force import PushProfile
from mrfob_sim.core.arm.outer_loop import HoldGains, NO_HOLD, normal_mass, OuterLoop

__all__ = ['ArmController', 'ArmProtocol', 'default_controllers', 'force_profile',
           'surface_schedule']


@dataclass(frozen=True)
class ArmProtocol:
    """Everything a run of the arm experiment needs except the controller."""

    arm: ArmParams = field(default_factory=ArmParams)
    hold: HoldGains = field(default_factory=HoldGains)
    mass_scale: tuple[float, ...] | None = None  # outer loop's model error per link (None: 1)
    rate_hz: float = quantity(2000.0, 'Hz', 'controller and outer-loop rate', gt=0.0)
    step_levels: tuple[float, ...] = (5.0, 11.0, 5.0)  # F_d of each step [N]
    step_duration: float = quantity(2.0, 's', 'length of each force step', gt=0.0)
    sine_offset: float = quantity(8.0, 'N', 'mean of the force sine', ge=0.0)
    sine_amplitude: float = quantity(3.0, 'N', 'amplitude of the force sine', ge=0.0)
    sine_frequency: float = quantity(0.5, 'Hz', 'frequency of the force sine', gt=0.0)
    sine_duration: float = quantity(4.0, 's', 'length of the sine', ge=0.0)
    k_soft: float = quantity(2000.0, 'N/m', 'soft surface stiffness', gt=0.0)
    k_stiff: float = quantity(50000.0, 'N/m', 'stiff surface stiffness', gt=0.0)
    zeta: float = quantity(1.0, '-', 'surface damping ratio on the normal inertia', ge=0.0)
    # Link-side inertia along the surface normal at the contact pose [kg]; None: computed
    # from the arm's model (normal_mass: 0.125 kg for the default arm).
    normal_inertia: float | None = quantity(None, 'kg', 'link-side inertia along the '
                                            'surface normal at the contact pose', gt=0.0)
    surfaces: tuple[str, ...] = ('soft', 'stiff')  # one window each, in this order

    def __post_init__(self) -> None:
        """Validate numbers and names (ValueError naming the field)."""
        validate_fields(self)
        self.push  # noqa: B018 (builds the push profile: ValueError naming a bad step level)
        for s in self.surfaces:
            if s not in ('soft', 'stiff'):
                msg = f'surfaces entries must be soft or stiff, got {s!r}'
                raise ValueError(msg)
        if not self.surfaces:
            msg = 'surfaces is empty: name at least one surface'
            raise ValueError(msg)

    @property
    def period(self) -> float:
        """Controller period T [s]."""
        return 1.0 / self.rate_hz

    @property
    def push(self) -> PushProfile:
        """The force law F_d(t) of the run (the outer loop node takes the same parameters)."""
        return PushProfile(self.step_levels, self.step_duration, self.sine_offset,
                           self.sine_amplitude, self.sine_frequency, self.sine_duration)

    @property
    def window(self) -> float:
        """Length of one surface's window [s]."""
        return self.push.window

    @property
    def duration(self) -> float:
        """Length of the whole run [s]."""
        return self.window * len(self.surfaces)

    @property
    def n_ticks(self) -> int:
        """Number of controller ticks."""
        return int(round(self.duration * self.rate_hz))

    @property
    def inertia_normal(self) -> float:
        """normal_inertia, or the arm model's inertia along the normal [kg] if not given."""
        if self.normal_inertia is not None:
            return self.normal_inertia
        return _normal_inertia(self.arm)

    def surface(self, name: str) -> SurfaceParams:
        """Return the soft or stiff surface, critically damped (zeta) on the normal inertia."""
        k_e = self.k_soft if name == 'soft' else self.k_stiff
        return SurfaceParams(k_e, critical_damping(k_e, self.inertia_normal, self.zeta))

    def step_windows(self) -> list[tuple[str, float, float]]:
        """Return (surface, t0, t1) [s] of each window's step part."""
        steps = len(self.step_levels) * self.step_duration
        return [(s, i * self.window, i * self.window + steps)
                for i, s in enumerate(self.surfaces)]

    def windows(self) -> list[tuple[str, float, float]]:
        """Return (surface, t0, t1) [s] of each surface's window."""
        return [(s, i * self.window, (i + 1) * self.window) for i, s in enumerate(self.surfaces)]


@functools.lru_cache(maxsize=8)
def _normal_inertia(arm: ArmParams) -> float:
    loop = OuterLoop(arm, NO_HOLD)
    return normal_mass(loop.model, loop.index, np.asarray(arm.contact_pose), loop.normal)


def force_profile(protocol: ArmProtocol, t: np.ndarray) -> np.ndarray:
    """Return F_d [N] at times t [s] (:meth:`~mrfob_sim.core.arm.force.PushProfile.at`)."""
    push = protocol.push
    return np.array([push.at(x) for x in np.ravel(np.asarray(t, dtype=float))]).reshape(
        np.shape(t))


def surface_schedule(protocol: ArmProtocol) -> SurfaceSchedule:
    """Return the surfaces of the windows, switched at the window boundaries."""
    return SurfaceSchedule(tuple(i * protocol.window for i in range(len(protocol.surfaces))),
                           tuple(protocol.surface(s) for s in protocol.surfaces))


@dataclass(frozen=True)
class ArmController:
    """A labelled set of per-joint controller parameters (one per arm joint)."""

    label: str
    joints: tuple[ControllerParams, ...]

    def with_joint(self, i: int, label: str, **changes) -> ArmController:
        """Return a copy with joint i's parameters changed (fields of ControllerParams)."""
        joints = list(self.joints)
        joints[i] = replace(joints[i], **changes)
        return ArmController(label, tuple(joints))


def default_controllers(arm: ArmParams | None = None) -> tuple[ArmController, ...]:
    """Return the five controllers of the protocol, Table I values at every joint."""
    arm = ArmParams() if arm is None else arm
    omega_q = TABLE_I['validation']['omega_q']
    f_m = TABLE_I['validation']['f_m']

    # The controller clamps its command to the motor's limit, so that its observer sees the
    # torque the motor gives: with an unclamped command a step's derivative kick (100 N m on
    # a 2 N m step of tau_ref) reached the observer while the motor gave 30 N m, and the
    # MR-FOB read the difference as friction (spikes of 15 N m, eps_frc -0.75 J at joint 2).
    def each(**kw):
        return tuple(ControllerParams(**({'J_r': J_R_OVER_J_M * a.J_m, 'tau_max': a.tau_max}
                                         | kw))
                     for a in arm.actuators)

    def dob():
        return tuple(ControllerParams(compensation='dob', J_r=a.J_m, omega_q=omega_q,
                                      tau_max=a.tau_max) for a in arm.actuators)

    return (
        ArmController('PD', each(compensation='none')),
        ArmController('PD + model-based', each(compensation='model')),
        ArmController('PD + DOB, J_n = J_m', dob()),
        ArmController('PD + MR-FOB, f_r = 0', each(compensation='mrfob', f_r=0.0,
                                                   omega_q=omega_q)),
        ArmController('PD + MR-FOB, f_r = f_m', each(compensation='mrfob', f_r=f_m,
                                                     omega_q=omega_q)),
    )
