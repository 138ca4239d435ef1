"""Passivity of the MR-FOB ports (paper Section III), continuous-time and sampled-data.

Model (paper eqs. 1 and 2; omega_q in rad/s, the paper quotes Hz: 100 Hz is 2 pi 100 rad/s)::

    J_m theta_ddot = tau_m - tau_e - tau_frc,        tau_e = k (theta - q)
    tau_m          = u + tau_frc_hat
    tau_frc_hat    = z - J_r omega_q theta_dot
    z_dot          = omega_q [ -z + (tau_m - tau_e) + (J_r omega_q - f_r) theta_dot ]

The last two lines are eq. (2) in the proper form of the observer contract. Every port model
below is assembled from these equations as a state-space system (states theta_dot,
delta = theta - q, z and those of the terminations); nothing is typed in from the printed
impedances. The ports (Fig. 3) and their impedances:

- ``environment``: input q_dot [rad/s], output -tau_e [N m]; Z in N m s/rad.
- ``control``: input nu with nu_dot = u [N m s], output tau_e [N m]; Z in 1/s. The controller
  closes this port as nu = C(s) (-tau_e), so the system side of the negative feedback maps
  nu -> tau_e; the paper's eq. (9) is this map (eq. 4 writes +Z_nu nu into -tau_e, a sign slip
  that the derivation does not reproduce: -tau_e = Z_q q_dot - Z_nu nu).
- ``friction``: input -tau_frc [N m], output theta_dot [rad/s]; an admittance in rad/(N m s).

A port's impedance depends on how the other two ports are terminated. Terminations are explicit
objects (:class:`EnvironmentLocked`, :class:`SpringEndFree`, :class:`EnvironmentImpedance`,
:class:`ControlOpen`, :class:`PDController`, :class:`NoFriction`, :class:`ViscousFriction`),
and each verdict prints the ones it used.

Verdict (footnote 2 of the paper): a port is passive iff its transfer function has no pole with
Re > 0, poles on the imaginary axis are simple with a real positive residue, and
Re[Z(j w)] >= 0 for all w. The sign test is exact: Re[Z(j w)] = p(w^2) / |den(j w)|^2 with
p = Re[num(j w) conj(den(j w))] a polynomial in x = w^2 (numpy.polynomial). p >= 0 on
x >= 0 is decided from the real non-negative roots of p: p is evaluated between consecutive
roots, at 0 and beyond the largest root. Coefficients of p below 1e-9 times the size of the
products that formed them are rounding residue and set to zero (so the decision is exact up to
a relative change of the parameters of that order). The minimum of Re[Z] and the frequency
where it occurs come from a dense logarithmic grid refined with a bounded scalar search.
Hidden (uncontrollable or unobservable) modes are reported; a hidden mode with Re > 0 makes the
verdict 'not passive' because the interconnection itself is then unstable.

Sampled-data formulation (beyond the paper). The controller of the observer contract runs at
period T [s]: at t = kT it samples theta_dot[k] and tau_e[k], computes
tau_m[k] = u[k] + z[k] - J_r omega_q theta_dot[k], updates
z[k+1] = a z[k] + (1 - a) [(tau_m[k] - tau_e[k]) + (J_r omega_q - f_r) theta_dot[k]],
a = exp(-omega_q T), and holds tau_m[k] over [kT, (k+1)T) (zero-order hold), or over
[(k+1)T, (k+2)T) with ``delay=True`` (one sample of computation delay; the observer still uses
its own tau_m[k] in the z update, as the contract says). The PD, when closed, is the core's
discrete PD: u[k] = P e[k] + D d[k], d[k] = a_d d[k-1] + (1 - a_d)(e[k] - e[k-1]) / T,
e = -tau_e (tau_ref = 0 in the linear analysis), a_d = exp(-omega_d T). The plant (and
whatever physical termination closes it: locked, free or a given environment, viscous
friction) is discretised exactly (zero-order hold) with a matrix exponential.

The continuous port variables are paired with samples as follows, and this is the choice that
makes the discrete test an exact energy statement rather than an approximation:

- physical ports (environment, friction): the port input (q_dot, or -tau_frc) is piecewise
  constant over the controller intervals, and the port output is its average over the same
  interval, y_bar[k] = (1/T) int_{kT}^{(k+1)T} y dt. Then the energy supplied through the port
  is exactly int u y dt = T sum_k u[k] y_bar[k], and u[k] -> y_bar[k] is a linear
  time-invariant discrete map. Its passivity (Re[Z_d(e^{j w T})] >= 0 plus stability) is
  therefore necessary for passivity of the sampled-data loop (sample-aligned piecewise-constant
  inputs are admissible inputs) and tends to the continuous verdict as T -> 0. It is not a
  statement about inputs varying inside a sample; a lone spring comes out exactly lossless,
  (k T / 2)(z + 1)/(z - 1), which shows the pairing adds no artificial damping.
- control port: nu and tau_e live in the controller, so the port is the sampled map
  nu[k] -> tau_e[k] with u[k] = (nu[k] - nu[k-1]) / T (backward difference, i.e. nu is the
  rectangle-rule integral of u). With this pairing the discrete PD above is itself passive
  at (-tau_e[k], nu[k]) (Re = P T / 2 + D(1 - a_d)(1 - a_d cos wT)/|1 - a_d e^{-jwT}|^2 > 0),
  so the paper's argument (passive controller on a passive control port) carries over.

The discrete test is exact as well: the bilinear (Cayley) map s = (2/T)(z - 1)/(z + 1) sends
the unit circle onto the imaginary axis, z = e^{j w T} <-> s = j Omega with
Omega = (2/T) tan(w T / 2), and preserves positive realness. The discrete port is mapped to
that continuous-time equivalent and the same polynomial test is applied in Omega^2 (a rational
function of cos w T); frequencies are reported as w in rad/s, w in [0, pi/T].

API (all SI units): :func:`port_model` builds a :class:`PortModel`, :func:`check_port` returns
a :class:`PortVerdict`, :func:`jr_margin` the smallest J_r that keeps a port passive,
:func:`standard_cases` the terminations the issue lists, and :func:`check_mrfob_parameters`
the small fast entry point used by the controller's runtime guard.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
import functools
import math

import numpy as np
from numpy.polynomial import polynomial as npoly
import scipy.linalg
import scipy.signal

from mrfob_control.core.validation import require_nonnegative, require_positive

__all__ = [
    'PORTS',
    'Case',
    'ControlOpen',
    'EnvironmentImpedance',
    'EnvironmentLocked',
    'JrMargin',
    'MrfobParameters',
    'NoFriction',
    'PDController',
    'PortModel',
    'PortVerdict',
    'Report',
    'Sampling',
    'SpringEndFree',
    'ViscousFriction',
    'check_mrfob_parameters',
    'check_port',
    'is_passive',
    'jr_margin',
    'observer_discrete_ss',
    'port_model',
    'positivity',
    'standard_cases',
]

PORTS = ('environment', 'control', 'friction')

# Relative size below which a coefficient of p(x) is rounding residue (see module docstring).
_COEF_RTOL = 1e-9
# Relative distance of a pole from the imaginary axis below which it counts as on the axis.
_AXIS_RTOL = 1e-11
# Residue (relative to the largest one) below which a mode is hidden from the port.
_HIDDEN_RTOL = 1e-9


# --------------------------------------------------------------------------------------------
# Parameters and terminations
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MrfobParameters:
    """Plant and MR-FOB parameters of eqs. (1) and (2); validated on construction."""

    J_m: float  # actuator reflected inertia J_m [kg m^2], > 0
    k: float  # series stiffness k [N m/rad], > 0
    J_r: float  # MR-FOB reference inertia J_r [kg m^2], > 0
    f_r: float = 0.0  # MR-FOB reference viscous friction f_r [N m s/rad], >= 0
    omega_q: float = 2.0 * math.pi * 100.0  # cut-off of Q(s) [rad/s] (not Hz), > 0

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
class PDController:
    """Control port termination: the PD of the contract, u = -(P + D omega_d s/(s+omega_d)) tau_e.

    tau_ref = 0 (linear analysis). Discrete version: the core's filtered backward difference.
    """

    P: float = 5.0  # proportional gain [-] (Table I)
    D: float = 0.1  # derivative gain [s] (Table I)
    omega_d: float = 2.0 * math.pi * 100.0  # derivative low-pass cut-off [rad/s] (core default)

    def __post_init__(self) -> None:
        """Validate: P, D finite and >= 0, omega_d finite and > 0."""
        object.__setattr__(self, 'P', require_nonnegative('P', self.P))
        object.__setattr__(self, 'D', require_nonnegative('D', self.D))
        object.__setattr__(self, 'omega_d', require_positive('omega_d', self.omega_d))

    def describe(self) -> str:
        """Return a one-line description."""
        return f'PD closed (P = {self.P:g}, D = {self.D:g} s, omega_d = {self.omega_d:.4g} rad/s)'


@dataclass(frozen=True)
class NoFriction:
    """Friction port termination: tau_frc = 0 (the worst case of Lemma 1)."""

    def describe(self) -> str:
        """Return a one-line description."""
        return 'no friction (tau_frc = 0)'


@dataclass(frozen=True)
class ViscousFriction:
    """Friction port termination: tau_frc = f_m theta_dot (Lemma 4)."""

    f_m: float  # actuator viscous friction f_m [N m s/rad], >= 0

    def __post_init__(self) -> None:
        """Validate: f_m finite and >= 0."""
        object.__setattr__(self, 'f_m', require_nonnegative('f_m', self.f_m))

    def describe(self) -> str:
        """Return a one-line description."""
        return f'viscous friction tau_frc = f_m theta_dot (f_m = {self.f_m:g} N m s/rad)'


EnvironmentTermination = EnvironmentLocked | SpringEndFree | EnvironmentImpedance
ControlTermination = ControlOpen | PDController
FrictionTermination = NoFriction | ViscousFriction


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


def standard_cases(f_m: float = 0.0, pd: PDController | None = None,
                   environment: EnvironmentImpedance | None = None) -> tuple[Case, ...]:
    """Return the terminations of the issue (and Lemma 4's variant when f_m > 0).

    environment port: control open, no friction; control open, viscous f_m; PD closed.
    control port: environment locked (no friction, viscous f_m).
    friction port: spring end free and environment locked, each without and with the PD.
    ``environment`` adds the control and friction ports closed by that environment.
    """
    pd = PDController() if pd is None else pd
    frictions: list[FrictionTermination] = [NoFriction()]
    if f_m > 0.0:
        frictions.append(ViscousFriction(f_m))
    cases = [Case('environment', control=ControlOpen(), friction=f) for f in frictions]
    cases.append(Case('environment', control=pd, friction=NoFriction()))
    envs: list[EnvironmentTermination] = [EnvironmentLocked()]
    if environment is not None:
        envs.append(environment)
    cases += [Case('control', environment=e, friction=f) for e in envs for f in frictions]
    for env in (SpringEndFree(), EnvironmentLocked(), *envs[1:]):
        cases += [Case('friction', environment=env, control=c) for c in (ControlOpen(), pd)]
    return tuple(cases)


# --------------------------------------------------------------------------------------------
# State-space assembly of eqs. (1) and (2)
# --------------------------------------------------------------------------------------------


class _Signals:
    """Linear signals as row vectors over [x; w] (hand-rolled: a 4-7 state model, no overhead)."""

    def __init__(self, names: Sequence[str], n_in: int) -> None:
        self.index = {n: i for i, n in enumerate(names)}
        self.n = len(names)
        self.width = self.n + n_in

    def zero(self) -> np.ndarray:
        return np.zeros(self.width)

    def state(self, name: str) -> np.ndarray:
        v = self.zero()
        v[self.index[name]] = 1.0
        return v

    def inp(self, i: int = 0) -> np.ndarray:
        v = self.zero()
        v[self.n + i] = 1.0
        return v


@dataclass(frozen=True)
class _Plant:
    """Continuous plant with its physical terminations closed: x_dot = A x + B [tau_m, w]."""

    A: np.ndarray
    B: np.ndarray  # columns: tau_m (applied motor torque), w (physical port input or zeros)
    c_tau_e: np.ndarray  # tau_e = c_tau_e x
    c_theta_dot: np.ndarray  # theta_dot = c_theta_dot x
    c_port: np.ndarray  # physical port output y = c_port x + d_port w (zeros for control port)
    d_port: float
    names: tuple[str, ...]


def _plant(params: MrfobParameters, case: Case) -> _Plant:
    """Eq. (1) with the environment and friction terminations of ``case`` closed."""
    env, fr = case.environment, case.friction
    names = ['theta_dot']
    if not isinstance(env, SpringEndFree):
        names.append('delta')  # spring deflection theta - q [rad]
    if isinstance(env, EnvironmentImpedance):
        names += ['q', 'q_dot']
    sg = _Signals(names, 2)  # inputs: tau_m, w
    tau_m, w = sg.inp(0), sg.inp(1)
    theta_dot = sg.state('theta_dot')
    tau_e = params.k * sg.state('delta') if 'delta' in sg.index else sg.zero()
    if case.port == 'friction':
        tau_frc = -w  # port input is -tau_frc
    elif isinstance(fr, ViscousFriction):
        tau_frc = fr.f_m * theta_dot
    else:
        tau_frc = sg.zero()
    rows = {'theta_dot': (tau_m - tau_e - tau_frc) / params.J_m}
    if 'delta' in sg.index:
        if case.port == 'environment':
            q_dot = w
        elif isinstance(env, EnvironmentImpedance):
            q_dot = sg.state('q_dot')
        else:  # locked
            q_dot = sg.zero()
        rows['delta'] = theta_dot - q_dot
    if isinstance(env, EnvironmentImpedance):
        q = sg.state('q')
        rows['q'] = sg.state('q_dot')
        rows['q_dot'] = (tau_e - env.d_e * sg.state('q_dot') - env.k_e * q) / env.J_e
    M = np.array([rows[n] for n in names])
    if case.port == 'environment':
        port = -tau_e
    elif case.port == 'friction':
        port = theta_dot
    else:
        port = sg.zero()
    n = sg.n
    return _Plant(M[:, :n], M[:, n:], tau_e[:n], theta_dot[:n], port[:n], float(port[n + 1]),
                  tuple(names))


def _continuous_ss(params: MrfobParameters, case: Case):
    """Return the closed continuous interconnection (A, B, C, D) from port input to output."""
    pl = _plant(params, case)
    n_p = pl.A.shape[0]
    names = [*pl.names, 'z']
    pd = case.control if isinstance(case.control, PDController) else None
    if pd is not None:
        names.append('w_d')  # derivative filter state: w_d_dot = omega_d (e - w_d)
    sg = _Signals(names, 1)
    xp = np.zeros((n_p, sg.width))
    xp[:, :n_p] = np.eye(n_p)
    tau_e, theta_dot = pl.c_tau_e @ xp, pl.c_theta_dot @ xp
    z, w_in = sg.state('z'), sg.inp(0)
    if case.port == 'control':
        u = w_in  # input u; nu = u / s is handled below
    elif pd is not None:
        e = -tau_e
        u = pd.P * e + pd.D * pd.omega_d * (e - sg.state('w_d'))
    else:
        u = sg.zero()
    tau_m = u + z - params.J_r * params.omega_q * theta_dot
    w_phys = w_in if case.port != 'control' else sg.zero()
    rows = list((pl.A @ xp) + np.outer(pl.B[:, 0], tau_m) + np.outer(pl.B[:, 1], w_phys))
    rows.append(params.omega_q * (-z + (tau_m - tau_e)
                                  + (params.J_r * params.omega_q - params.f_r) * theta_dot))
    if pd is not None:
        rows.append(pd.omega_d * (-tau_e - sg.state('w_d')))
    M = np.array(rows)
    n = sg.n
    A, B = M[:, :n], M[:, n:]
    if case.port == 'control':
        # Z_nu(s) = s C (sI - A)^-1 B = C A (sI - A)^-1 B + C B (C B = 0: tau_e has no
        # feedthrough from u), the exact realisation of nu -> tau_e with u = s nu.
        C = tau_e[:n][None, :]
        return A, B, C @ A, C @ B, tuple(names)
    y = pl.c_port @ xp + pl.d_port * w_in
    return A, B, y[None, :n], np.array([[y[n]]]), tuple(names)


# Cached: the plant does not depend on J_r, f_r, omega_q, so margins and maps reuse it.
@functools.lru_cache(maxsize=512)
def _zoh_cached(A_bytes: bytes, n: int, B_bytes: bytes, c_port_bytes: bytes, T: float):
    A = np.frombuffer(A_bytes).reshape(n, n)
    B = np.frombuffer(B_bytes).reshape(n, -1)
    c = np.frombuffer(c_port_bytes)
    # Van Loan: expm([[A, I, 0], [0, 0, I], [0, 0, 0]] T) holds Phi = e^{AT},
    # Psi = int_0^T e^{As} ds and Lam = int_0^T int_0^s e^{Ar} dr ds.
    big = np.zeros((3 * n, 3 * n))
    big[:n, :n] = A
    big[:n, n:2 * n] = np.eye(n)
    big[n:2 * n, 2 * n:] = np.eye(n)
    E = scipy.linalg.expm(big * T)
    Psi, Lam = E[:n, n:2 * n], E[:n, 2 * n:]
    dPhi = A @ Psi  # Phi - I, without the cancellation of forming e^{AT} - I
    Gam = Psi @ B
    c_bar = c @ Psi / T  # average of the port output over the interval
    d_bar = c @ Lam @ B / T
    out = (dPhi, Gam, c_bar, d_bar)
    for arr in out:
        arr.setflags(write=False)  # cached: shared between calls
    return out


def _zoh(pl: _Plant, T: float):
    """Exact ZOH discretisation of the plant and of the interval average of its port output."""
    A = np.ascontiguousarray(pl.A, dtype=float)
    B = np.ascontiguousarray(pl.B, dtype=float)
    c = np.ascontiguousarray(pl.c_port, dtype=float)
    return _zoh_cached(A.tobytes(), A.shape[0], B.tobytes(), c.tobytes(), float(T))


def _observer_step(params: MrfobParameters, T: float, z, u, tau_e, theta_dot):
    """Contract's discrete MR-FOB on linear signals: return (tau_m[k], z[k+1] - z[k]).

    tau_m[k] = u[k] + z[k] - J_r omega_q theta_dot[k] (no clamp in the linear analysis) and
    z[k+1] = a z[k] + (1 - a) [(tau_m[k] - tau_e[k]) + (J_r omega_q - f_r) theta_dot[k]],
    a = exp(-omega_q T); 1 - a is formed with expm1 to keep its digits for small omega_q T.
    """
    tau_m = u + z - params.J_r * params.omega_q * theta_dot
    one_minus_a = -math.expm1(-params.omega_q * T)
    dz = one_minus_a * (-z + (tau_m - tau_e)
                        + (params.J_r * params.omega_q - params.f_r) * theta_dot)
    return tau_m, dz


def observer_discrete_ss(params: MrfobParameters, T: float):
    """Return (Phi, B, C, D) of the discrete MR-FOB: state z, inputs [u, tau_e, theta_dot].

    Output tau_m [N m]. The same rows build the sampled-data loop, so a test that runs this
    model against the core's step function checks the loop the analysis uses.
    """
    sg = _Signals(['z'], 3)
    tau_m, dz = _observer_step(params, require_positive('T', T), sg.state('z'), sg.inp(0),
                               sg.inp(1), sg.inp(2))
    return (np.array([[1.0 + dz[0]]]), dz[None, 1:], tau_m[None, :1], tau_m[None, 1:])


def _discrete_ss(params: MrfobParameters, case: Case, sampling: Sampling):
    """Return the closed sampled-data loop (Delta, B, C, D), Phi = I + Delta, from port input."""
    T = sampling.period
    pl = _plant(params, case)
    n_p = pl.A.shape[0]
    dPhi, Gam, c_bar, d_bar = _zoh(pl, T)
    pd = case.control if isinstance(case.control, PDController) else None
    names = [*pl.names, 'z']
    if pd is not None:
        names += ['d_prev', 'e_prev']  # filtered derivative d[k-1] and e[k-1] (core PD)
    if sampling.delay:
        names.append('tau_m_prev')  # torque computed at the previous tick, applied now
    if case.port == 'control':
        names.append('nu_prev')
    sg = _Signals(names, 1)
    xp = np.zeros((n_p, sg.width))
    xp[:, :n_p] = np.eye(n_p)
    tau_e, theta_dot = pl.c_tau_e @ xp, pl.c_theta_dot @ xp
    z, w_in = sg.state('z'), sg.inp(0)
    e = -tau_e
    if case.port == 'control':
        u = (w_in - sg.state('nu_prev')) / T
    elif pd is not None:
        a_d = math.exp(-pd.omega_d * T)
        one_minus_ad = -math.expm1(-pd.omega_d * T)
        d = a_d * sg.state('d_prev') + one_minus_ad * (e - sg.state('e_prev')) / T
        u = pd.P * e + pd.D * d
    else:
        u = sg.zero()
    tau_c, dz = _observer_step(params, T, z, u, tau_e, theta_dot)  # computed tau_m[k]
    tau_app = sg.state('tau_m_prev') if sampling.delay else tau_c
    w_phys = w_in if case.port != 'control' else sg.zero()
    # Rows of Delta = Phi_cl - I (next state minus current state), formed without cancellation.
    rows = list(dPhi @ xp + np.outer(Gam[:, 0], tau_app) + np.outer(Gam[:, 1], w_phys))
    rows.append(dz)
    if pd is not None:
        rows.append(d - sg.state('d_prev'))
        rows.append(e - sg.state('e_prev'))
    if sampling.delay:
        rows.append(tau_c - sg.state('tau_m_prev'))
    if case.port == 'control':
        rows.append(w_in - sg.state('nu_prev'))
    M = np.array(rows)
    n = sg.n
    if case.port == 'control':
        y = tau_e  # sampled tau_e[k]
    else:
        y = c_bar @ xp + d_bar[0] * tau_app + d_bar[1] * w_phys
    return M[:, :n], M[:, n:], y[None, :n], np.array([[y[n]]]), tuple(names)


def _bilinear_to_continuous(dPhi, B, C, D, T):
    """Map a discrete system (Phi = I + dPhi) by s = (2/T)(z-1)/(z+1) to continuous form.

    Z_d(e^{j w T}) = Z_c(j Omega), Omega = (2/T) tan(w T / 2); stability and positive realness
    are preserved. A_c = alpha dPhi (2I + dPhi)^-1, B_c = B, C_c = 2 alpha C (2I + dPhi)^-2,
    D_c = D - C (2I + dPhi)^-1 B with alpha = 2/T.
    """
    n = dPhi.shape[0]
    alpha = 2.0 / T
    S = 2.0 * np.eye(n) + dPhi  # I + Phi
    Sinv = np.linalg.inv(S)
    A_c = alpha * dPhi @ Sinv
    C_c = 2.0 * alpha * C @ Sinv @ Sinv
    D_c = D - C @ Sinv @ B
    return A_c, B, C_c, D_c


# --------------------------------------------------------------------------------------------
# Port model and exact positivity test
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PortModel:
    """A port's transfer function Z(s) (continuous) or Z_d(z) (sampled) and its realisation.

    ``(A, B, C, D)`` is the continuous-time form the exact test works on: the system itself,
    or for a sampled port its bilinear image in s = j Omega (module docstring); ``Phi, Bd, Cd,
    Dd`` is the discrete model itself. ``num``/``den`` are descending coefficients in s, or in z
    when ``sampling`` is given.
    """

    params: MrfobParameters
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
        num, den = scipy.signal.ss2tf(self.Phi, self.Bd, self.Cd, self.Dd)
        return np.atleast_1d(num[0]), den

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


def port_model(params: MrfobParameters, case: Case, sampling: Sampling | None = None) -> PortModel:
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


def _lemma_hint(params: MrfobParameters, case: Case, sampling: Sampling | None) -> str:
    """Closed-form condition of the derivation, where one exists (continuous, no PD)."""
    if sampling is not None or case.port == 'friction':
        return ''
    if case.port == 'environment' and not isinstance(case.control, ControlOpen):
        return ''
    if case.port == 'control' and not isinstance(case.environment, EnvironmentLocked):
        return ''
    f_m = case.friction.f_m if isinstance(case.friction, ViscousFriction) else 0.0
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
            reason = f'unstable: {kind} at {where} = {_fmt(pz)} ({cond})'
            break
        if abs(p.real) <= axis_tol and s:
            dup = int(np.sum(np.abs(lam - p) <= 1e-6 * max(abs(p), 1.0))) > 1
            if (not ok) or dup or r.real <= 0.0 or abs(r.imag) > 1e-6 * abs(r):
                reason = (f'pole on the stability boundary at {where} = {_fmt(pz)} that is '
                          'not simple with a real positive residue')
                break
    cnum, cden = model.exact_tf
    return _Decision(not reason, reason, lam, seen, cnum, cden, positivity(cnum, cden))


def _clean_tf(A, B, C, D, lam):
    """Transfer function by scipy.signal.ss2tf with its rounding residue set to zero.

    ss2tf forms num = poly(A - B C) + (D - 1) poly(A) from eigenvalues, so a coefficient that is
    zero in exact arithmetic (e.g. Z(0) = 0 for the control port) comes out as roughly eps
    times the elementary symmetric function of the eigenvalue moduli. Coefficients below
    1e-9 of that size are zeroed; otherwise the sign test would read noise at w = 0.
    """
    num, den = scipy.signal.ss2tf(A, B, C, D)
    num = np.array(np.atleast_1d(num[0]), dtype=float)
    den = np.array(den, dtype=float)
    d = float(D[0, 0])
    lam_n = np.linalg.eigvals(A - B @ C) if A.size else np.array([])
    s_den = np.poly(-np.abs(lam)) if lam.size else np.ones(1)
    s_num = (np.poly(-np.abs(lam_n)) if lam_n.size else np.ones(1)) + abs(d - 1.0) * s_den
    s_num = s_num + abs(d) * s_den
    num[np.abs(num) <= _COEF_RTOL * s_num] = 0.0
    den[np.abs(den) <= _COEF_RTOL * s_den] = 0.0
    return num, den


def _to_z(sampling: Sampling | None, p: complex) -> complex:
    """Pole of the bilinear form back to the z-plane (identity in continuous time)."""
    if sampling is None:
        return complex(p)
    h = sampling.period / 2.0
    return complex((1.0 + p * h) / (1.0 - p * h))


def _fmt(c: complex) -> str:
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


def is_passive(params: MrfobParameters, case: Case, sampling: Sampling | None = None) -> bool:
    """Return the exact passivity decision only (stability and sign), no minimum search."""
    dec = _decide(port_model(params, case, sampling))
    return dec.stable and dec.pos.nonnegative


def jr_margin(params: MrfobParameters, case: Case, sampling: Sampling | None = None, *,
              ratio_range: tuple[float, float] = (1e-3, 1e3), rtol: float = 1e-9) -> JrMargin:
    """Range of J_r keeping the port passive: log grid over J_r/J_m, then bisection.

    Every evaluation is the exact test. The first run of passive grid points is refined at
    both ends by bisection in log J_r to a relative width ``rtol``; in continuous time the
    run is unbounded above, in sampled-data form a large J_r omega_q T destabilises the loop.
    """
    lo_r, hi_r = ratio_range
    grid = np.logspace(math.log10(lo_r), math.log10(hi_r), 25)

    def ok(log_ratio: float) -> bool:
        return is_passive(replace(params, J_r=math.exp(log_ratio) * params.J_m), case,
                           sampling)

    logs = [math.log(r) for r in grid]
    flags = [ok(t) for t in logs]
    searched = (lo_r * params.J_m, hi_r * params.J_m)
    method = 'log grid (4 per decade) + bisection on the exact test'
    if not any(flags):
        return JrMargin(None, None, searched, False, method)
    i = flags.index(True)
    j = i
    while j + 1 < len(flags) and flags[j + 1]:
        j += 1
    interval = not any(flags[j + 1:])

    def bisect(fail: float, good: float) -> float:
        while abs(good - fail) > rtol:
            mid = 0.5 * (fail + good)
            if ok(mid):
                good = mid
            else:
                fail = mid
        return good

    lo = searched[0] if i == 0 else math.exp(bisect(logs[i - 1], logs[i])) * params.J_m
    hi = None if j == len(flags) - 1 else math.exp(bisect(logs[j + 1], logs[j])) * params.J_m
    return JrMargin(lo, hi, searched, interval, method)


# --------------------------------------------------------------------------------------------
# Runtime-guard entry point
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Report:
    """Verdicts for a parameter set; ``passive`` is True iff every verdict is."""

    passive: bool
    reason: str  # first violated condition, or a summary when all are passive
    verdicts: tuple[PortVerdict, ...]

    def table(self) -> str:
        """Return a fixed-width table: port, terminations, verdict, min Re, w, margin."""
        head = ('port', 'terminations', 'sampling', 'verdict', 'min Re[Z]', 'unit', 'at w [rad/s]',
                'J_r margin')
        rows = [head]
        for v in self.verdicts:
            rows.append((v.port, v.terminations,
                         v.sampling.describe() if v.sampling else 'continuous',
                         'passive' if v.passive else ('NOT passive' if v.stable else 'UNSTABLE'),
                         f'{v.min_re:.4g}', v.unit, f'{v.w_min:.5g}',
                         v.margin.describe() if v.margin else '-'))
        widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
        lines = ['  '.join(c.ljust(wd) for c, wd in zip(r, widths, strict=True)).rstrip()
                 for r in rows]
        lines.insert(1, '  '.join('-' * wd for wd in widths))
        return '\n'.join(lines)


def sampled_guard_cases() -> tuple[Case, ...]:
    """Return the cases a runtime guard checks at the controller's sample period.

    Only Lemma 1's environment-port case (control port open, no friction) discriminates
    between parameter sets once sampled: the PD-closed environment port and the control port
    fail by O(T^2) and O(T) for every J_r (docs/passivity.md), so checking them would only
    report "not passive" for every setting.
    """
    return (Case('environment', control=ControlOpen(), friction=NoFriction()),)


def check_mrfob_parameters(J_m: float, k: float, J_r: float, f_r: float, omega_q: float, *,
                           f_m: float = 0.0, sample_period: float | None = None,
                           delay: bool = False, pd: PDController | None = None,
                           ports: Sequence[str] = ('environment', 'control'),
                           cases: Sequence[Case] | None = None,
                           margin: bool = False) -> Report:
    """Accept or reject an MR-FOB parameter set (runtime guard); fast (about 1 ms per port).

    Parameters
    ----------
    J_m : actuator inertia [kg m^2].  k : series stiffness [N m/rad].
    J_r : reference inertia [kg m^2].  f_r : reference viscous friction [N m s/rad].
    omega_q : Q(s) cut-off [rad/s] (not Hz).
    f_m : viscous friction assumed in the plant (Lemma 4) [N m s/rad]; 0 is the worst case.
    sample_period : controller period T [s]; None for the continuous-time verdict.
    delay : one sample of computation delay (sampled-data only).
    pd : PD gains used for terminations with the PD closed (default Table I).
    ports : ports whose standard cases are checked. The default leaves out the friction port:
        with any stiff termination it is not passive for any J_r (see docs/passivity.md), so it
        cannot discriminate between parameter sets.
    cases : explicit cases instead of :func:`standard_cases` filtered by ``ports``.
    margin : also compute the J_r margin of each case (slower: ~50 exact tests per case).

    Returns
    -------
    Report with ``passive``, ``reason`` (the violated condition) and one verdict per case.
    Invalid numbers raise ValueError naming the value and the rule.
    """
    params = MrfobParameters(J_m=J_m, k=k, J_r=J_r, f_r=f_r, omega_q=omega_q)
    require_nonnegative('f_m', f_m)
    for p in ports:
        if p not in PORTS:
            msg = f'port = {p!r} must be one of {PORTS}'
            raise ValueError(msg)
    sampling = None if sample_period is None else Sampling(sample_period, delay)
    if cases is None:
        cases = [c for c in standard_cases(f_m, pd) if c.port in ports]
        if f_m > 0.0:  # the guard uses the friction the user claims, not also the worst case
            cases = [c for c in cases if not (c.port in ('environment', 'control')
                                               and isinstance(c.friction, NoFriction)
                                               and not isinstance(c.control, PDController))]
    verdicts = tuple(check_port(port_model(params, c, sampling), margin=margin) for c in cases)
    failed = [v for v in verdicts if not v.passive]
    if failed:
        v = failed[0]
        reason = f'{v.port} port [{v.terminations}]: {v.reason}'
    else:
        reason = f'all {len(verdicts)} port checks passive'
    return Report(not failed, reason, verdicts)
