"""Parameters of the system S and the terminations of its ports (Fig. 3 of the paper).

A port's impedance depends on how the other two ports are terminated; a :class:`Case` names the
port analysed and the terminations of the others. See :mod:`mrfob_control.core.passivity` for
the model and the ports.
"""

from __future__ import annotations

from dataclasses import dataclass

from mrfob_control.core.pd import DEFAULT_OMEGA_D
from mrfob_control.core.table_i import TABLE_I
from mrfob_control.core.validation import require_nonnegative, require_positive

__all__ = [
    'PORTS',
    'Case',
    'ControlOpen',
    'ControlTermination',
    'EnvironmentImpedance',
    'EnvironmentLocked',
    'EnvironmentTermination',
    'FrictionFree',
    'FrictionTermination',
    'FrictionViscous',
    'PDClosed',
    'Sampling',
    'SpringEndFree',
    'SystemParams',
    'standard_cases',
]

PORTS = ('environment', 'control', 'friction')


@dataclass(frozen=True)
class SystemParams:
    """The system S of the paper's Fig. 3: actuator eq. (1) + MR-FOB eq. (2); validated.

    Every field is required, in the order of :func:`check_mrfob_parameters`. omega_q has no
    default: Table I gives 2 pi 100 rad/s (simulation) and 2 pi 20 rad/s (validation, the
    default of ``core.observer.MRFOBParams``), and a silent choice would decide the verdict.
    """

    J_m: float  # actuator reflected inertia J_m [kg m^2], > 0
    k: float  # series stiffness k [N m/rad], > 0
    J_r: float  # MR-FOB reference inertia J_r [kg m^2], > 0
    f_r: float  # MR-FOB reference viscous friction f_r [N m s/rad], >= 0
    omega_q: float  # cut-off of Q(s) [rad/s] (not Hz), > 0

    def __post_init__(self) -> None:
        """Validate: J_m, k, J_r, omega_q finite and > 0; f_r finite and >= 0."""
        for name in ('J_m', 'k', 'J_r', 'omega_q'):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        object.__setattr__(self, 'f_r', require_nonnegative('f_r', self.f_r))


@dataclass(frozen=True)
class EnvironmentLocked:
    """Environment port termination: the spring end is held, q_dot = 0."""

    def describe(self) -> str:
        """Return a one-line description."""
        return 'environment locked (q_dot = 0)'


@dataclass(frozen=True)
class SpringEndFree:
    """Environment port termination: the spring end is free and massless, tau_e = 0."""

    def describe(self) -> str:
        """Return a one-line description."""
        return 'spring end free (tau_e = 0)'


@dataclass(frozen=True)
class EnvironmentImpedance:
    """Environment port termination: tau_e = (J_e s^2 + d_e s + k_e) q (paper Section IV)."""

    J_e: float  # environment inertia J_e [kg m^2], > 0
    d_e: float = 0.0  # environment damping d_e [N m s/rad], >= 0
    k_e: float = 0.0  # environment stiffness k_e [N m/rad], >= 0

    def __post_init__(self) -> None:
        """Validate: J_e finite and > 0 (needed for a state model), d_e and k_e >= 0."""
        object.__setattr__(self, 'J_e', require_positive('J_e', self.J_e))
        object.__setattr__(self, 'd_e', require_nonnegative('d_e', self.d_e))
        object.__setattr__(self, 'k_e', require_nonnegative('k_e', self.k_e))

    def describe(self) -> str:
        """Return a one-line description."""
        return (f'environment J_e = {self.J_e:g} kg m^2, d_e = {self.d_e:g} N m s/rad, '
                f'k_e = {self.k_e:g} N m/rad')


@dataclass(frozen=True)
class ControlOpen:
    """Control port termination: nu = 0, i.e. u = 0 (no force controller)."""

    def describe(self) -> str:
        """Return a one-line description."""
        return 'control port open (nu = 0)'


@dataclass(frozen=True)
class PDClosed:
    """Control port termination: the PD of the contract, u = -(P + D omega_d s/(s+omega_d)) tau_e.

    tau_ref = 0 (linear analysis). Discrete version: the core's filtered backward difference.
    """

    P: float = TABLE_I['validation']['P']  # proportional gain [-] (Table I)
    D: float = TABLE_I['validation']['D']  # derivative gain [s] (Table I)
    omega_d: float = DEFAULT_OMEGA_D  # derivative low-pass cut-off [rad/s] (the core PD's)

    def __post_init__(self) -> None:
        """Validate: P, D finite and >= 0, omega_d finite and > 0."""
        object.__setattr__(self, 'P', require_nonnegative('P', self.P))
        object.__setattr__(self, 'D', require_nonnegative('D', self.D))
        object.__setattr__(self, 'omega_d', require_positive('omega_d', self.omega_d))

    def describe(self) -> str:
        """Return a one-line description."""
        return f'PD closed (P = {self.P:g}, D = {self.D:g} s, omega_d = {self.omega_d:.4g} rad/s)'


@dataclass(frozen=True)
class FrictionFree:
    """Friction port termination: tau_frc = 0 (the worst case of Lemma 1)."""

    def describe(self) -> str:
        """Return a one-line description."""
        return 'no friction (tau_frc = 0)'


@dataclass(frozen=True)
class FrictionViscous:
    """Friction port termination: tau_frc = f_m theta_dot (Lemma 4)."""

    f_m: float  # actuator viscous friction f_m [N m s/rad], >= 0

    def __post_init__(self) -> None:
        """Validate: f_m finite and >= 0."""
        object.__setattr__(self, 'f_m', require_nonnegative('f_m', self.f_m))

    def describe(self) -> str:
        """Return a one-line description."""
        return f'viscous friction tau_frc = f_m theta_dot (f_m = {self.f_m:g} N m s/rad)'


EnvironmentTermination = EnvironmentLocked | SpringEndFree | EnvironmentImpedance
ControlTermination = ControlOpen | PDClosed
FrictionTermination = FrictionFree | FrictionViscous


@dataclass(frozen=True)
class Case:
    """One port and the terminations of the two other ports (the one analysed is None)."""

    port: str  # 'environment', 'control' or 'friction'
    environment: EnvironmentTermination | None = None
    control: ControlTermination | None = None
    friction: FrictionTermination | None = None

    def __post_init__(self) -> None:
        """Validate: a known port, its own termination None, the others given."""
        if self.port not in PORTS:
            msg = f'port = {self.port!r} must be one of {PORTS}'
            raise ValueError(msg)
        for name in PORTS:
            term = getattr(self, name)
            if name == self.port and term is not None:
                msg = f'the {name} port is analysed, its termination must be None'
                raise ValueError(msg)
            if name != self.port and term is None:
                msg = f'the {name} port needs a termination when the {self.port} port is analysed'
                raise ValueError(msg)

    def describe(self) -> str:
        """Return the terminations as one line, e.g. 'control port open (nu = 0); no friction'."""
        return '; '.join(getattr(self, n).describe() for n in PORTS if n != self.port)


@dataclass(frozen=True)
class Sampling:
    """Sampled-data controller: period T and an optional one-sample computation delay."""

    period: float  # controller period T [s], > 0
    delay: bool = False  # tau_m[k] applied over [(k+1)T, (k+2)T) instead of [kT, (k+1)T)

    def __post_init__(self) -> None:
        """Validate: period finite and > 0."""
        object.__setattr__(self, 'period', require_positive('sample_period', self.period))

    def describe(self) -> str:
        """Return a one-line description."""
        delay = ', one-sample delay' if self.delay else ''
        return f'sampled T = {self.period:g} s ({1.0 / self.period:g} Hz){delay}'


def standard_cases(f_m: float = 0.0, pd: PDClosed | None = None,
                   environment: EnvironmentImpedance | None = None) -> tuple[Case, ...]:
    """Return the standard cases: every port under the terminations below (Lemma 4's if f_m > 0).

    environment port: control open, no friction; control open, viscous f_m; PD closed.
    control port: environment locked (no friction, viscous f_m).
    friction port: spring end free and environment locked, each without and with the PD.
    ``environment`` adds the control and friction ports closed by that environment.
    """
    pd = PDClosed() if pd is None else pd
    frictions: list[FrictionTermination] = [FrictionFree()]
    if f_m > 0.0:
        frictions.append(FrictionViscous(f_m))
    cases = [Case('environment', control=ControlOpen(), friction=f) for f in frictions]
    cases.append(Case('environment', control=pd, friction=FrictionFree()))
    envs: list[EnvironmentTermination] = [EnvironmentLocked()]
    if environment is not None:
        envs.append(environment)
    cases += [Case('control', environment=e, friction=f) for e in envs for f in frictions]
    for env in (SpringEndFree(), EnvironmentLocked(), *envs[1:]):
        cases += [Case('friction', environment=env, control=c) for c in (ControlOpen(), pd)]
    return tuple(cases)
