"""Stability of the sampled loop the controller runs: actuator + MR-FOB + PD at its period.

Passivity (the rest of this package) is a property of ports; a parameter set can also make the
loop itself diverge at the controller period T, whatever the environment does. The loop judged
here is the controller's own (tau_ref = 0, no friction: the worst case of Lemma 1, viscous
friction only adds damping), with k = 0, 1, ... the ticks::

    plant     x[k+1] = Phi x[k] + Gamma tau_app[k]     eq. (1) with the environment closed,
              exact ZOH: the actuator holds a command over a period
    velocity  v[k] = theta_dot(kT)                     (velocity = given), or
              v[k] = a_v v[k-1] + (1 - a_v)(theta[k] - theta[k-1]) / T    (estimated)
    PD        e[k] = -tau_e[k],  d[k] = a_d d[k-1] + (1 - a_d)(e[k] - e[k-1]) / T,
              u[k] = P e[k] + D d[k]
    MR-FOB    tau_c[k] = u[k] + z[k] - J_r omega_q v[k]
              z[k+1] = a z[k] + (1 - a)[(tau_o[k] - tau_e[k]) + (J_r omega_q - f_r) v[k]]
    delay     tau_app[k] = tau_c[k - d]

with a = exp(-omega_q T), a_d = exp(-omega_d T), a_v = exp(-omega_v T) (the core's kernels,
``compensation.controller_step``). tau_o is the torque the observer integrates: its own command
tau_c[k] (``observer_torque = 'command'``: lockstep, the offline runner, the joint_state
interface) or the torque the actuator reports it applied over the interval, tau_app[k]
(``'applied'``: the real-time mrfob interface). d = 0 is lockstep (and the offline runner
without its delay option); in real time the command of the state stamped kT comes back
0.5-1.5 ms later at 2 kHz (docs/realtime.md), one to three ticks. The bound only falls with
d, so the controller refuses what is unstable at d = 0 and warns about d = 1.

Terminations: the loop is judged with the spring end free (tau_e = 0: an environment of no
impedance) and with the environment locked (q_dot = 0: infinite impedance). Both are passive
environments, so a set that is unstable under either diverges with a real passive environment
(or one as close to it as you like): refusing it is never wrong. Stable under both is not a
proof for every passive environment in between (sampled-data passivity would be, the guard's
warning); docs/passivity.md sweeps environments between the two. A pole on the unit circle is
not counted as unstable: the free, frictionless motor coasts (z = 1), as it does without the
controller.

Closed form, spring end free, velocity given, f_r = 0 (with c = J_r omega_q T / J_m): the
observer's sampled velocity feedback J_r omega_q theta_dot on the motor J_m gives
``(lambda - 1)(lambda - 1 + c)`` without delay, stable iff c < 2; with one sample of delay
``(lambda - 1)(lambda^2 - lambda + c)`` (command: c < 1) and
``(lambda - 1)(lambda^2 - a lambda + c - 1 + a)`` (applied: c < 2 - a). The spring, the PD and
f_r move these little at 2 kHz (sqrt(k / J_m) T = 0.01); the verdict uses the eigenvalues of
the whole loop, not these formulas (tests/control/test_loop_stability.py checks both against
each other and against the offline runner's kernels on both sides of the bound).
"""

from __future__ import annotations

from dataclasses import dataclass, MISSING, replace
import math

import numpy as np

from mrfob_control.core.pd import PDParams
from mrfob_control.core.validation import choice, quantity, validate_fields
from mrfob_control.core.velocity import DEFAULT_OMEGA_V

from .scan import passing_run
from .statespace import _plant, _zoh
from .terminations import (
    Case,
    EnvironmentLocked,
    EnvironmentTermination,
    FrictionFree,
    FrictionViscous,
    PDClosed,
    SpringEndFree,
    SystemParams,
)

__all__ = ['OBSERVER_TORQUES', 'LoopStability', 'LoopTiming', 'free_end_bound', 'free_end_omega_q',
           'loop_poles', 'loop_stability', 'stable_omega_q']

OBSERVER_TORQUES = ('command', 'applied')
# |z| above 1 + this is unstable (poles on the circle, e.g. the coasting motor, are not).
_UNIT_TOL = 1e-9
_LOCKED = EnvironmentLocked()
_TERMINATIONS = (SpringEndFree(), _LOCKED)


@dataclass(frozen=True)
class LoopTiming:
    """How the controller closes the loop: its period, delay, observer input and velocity."""

    period: float = quantity(MISSING, 's', 'controller period T', gt=0.0)
    delay: int = 0  # ticks from the measurement to the command's application, d >= 0
    observer_torque: str = choice('command', OBSERVER_TORQUES, 'torque the observer '
                                  'integrates: its own command or the one the actuator applied')
    velocity: str = choice('given', ('given', 'estimated'), "theta' source")
    omega_v: float = quantity(DEFAULT_OMEGA_V, 'rad/s', 'velocity estimator cut-off omega_v',
                              gt=0.0, allow_inf=True)

    def __post_init__(self) -> None:
        """Validate: period finite > 0, delay an integer >= 0, the choices, omega_v > 0."""
        validate_fields(self)
        if isinstance(self.delay, bool) or not isinstance(self.delay, int) or self.delay < 0:
            msg = f'delay = {self.delay!r} must be an integer >= 0 (ticks)'
            raise ValueError(msg)

    def describe(self) -> str:
        """Return e.g. '2000 Hz, one-tick delay, observer on the applied torque'."""
        delay = {0: 'no delay', 1: 'one-tick delay'}.get(self.delay, f'{self.delay}-tick delay')
        parts = [f'{1.0 / self.period:g} Hz', delay]
        if self.delay:
            parts.append(f'observer on the {self.observer_torque} torque')
        if self.velocity == 'estimated':
            parts.append(f"theta' estimated (omega_v {self.omega_v:.4g} rad/s)")
        return ', '.join(parts)


def _loop_matrix(params: SystemParams, pd: PDParams | PDClosed, timing: LoopTiming,
                 environment: EnvironmentTermination, f_m: float) -> np.ndarray:
    """Return the closed loop's state transition matrix (the equations of the module)."""
    T = timing.period
    friction = FrictionViscous(f_m) if f_m > 0.0 else FrictionFree()
    pl = _plant(params, Case('control', environment=environment, friction=friction))
    # ZOH with the interval average of theta_dot as "port output": theta[k+1] - theta[k].
    dPhi, Gam, v_bar, dv_bar = _zoh(replace(pl, c_port=pl.c_theta_dot, d_port=0.0), T)
    n_p = pl.A.shape[0]
    names = [*pl.names, 'z', 'd_prev', 'e_prev']
    if timing.velocity == 'estimated':
        names.append('v_est')
    delayed = [f'tau_{i}' for i in range(1, timing.delay + 1)]  # tau_i = tau_c[k - i]
    names += delayed
    n = len(names)
    ix = {name: i for i, name in enumerate(names)}

    def unit(name: str) -> np.ndarray:
        v = np.zeros(n)
        v[ix[name]] = 1.0
        return v

    xp = np.zeros((n_p, n))
    xp[:, :n_p] = np.eye(n_p)
    tau_e = pl.c_tau_e @ xp
    v = unit('v_est') if timing.velocity == 'estimated' else pl.c_theta_dot @ xp
    e = -tau_e
    a_d = math.exp(-pd.omega_d * T)  # 0 for omega_d = inf (unfiltered difference)
    d = a_d * unit('d_prev') + (1.0 - a_d) * (e - unit('e_prev')) / T
    g = params.J_r * params.omega_q
    tau_c = pd.P * e + pd.D * d + unit('z') - g * v
    tau_app = unit(delayed[-1]) if delayed else tau_c
    tau_o = tau_app if timing.observer_torque == 'applied' else tau_c
    one_minus_a = -math.expm1(-params.omega_q * T)
    M = np.zeros((n, n))
    M[:n_p] = xp + dPhi @ xp + np.outer(Gam[:, 0], tau_app)
    M[ix['z']] = unit('z') + one_minus_a * (-unit('z') + tau_o - tau_e
                                            + (g - params.f_r) * v)
    M[ix['d_prev']] = d
    M[ix['e_prev']] = e
    if timing.velocity == 'estimated':
        a_v = math.exp(-timing.omega_v * T)
        M[ix['v_est']] = a_v * unit('v_est') + (1.0 - a_v) * (v_bar @ xp + dv_bar[0] * tau_app)
    for i, name in enumerate(delayed):
        M[ix[name]] = tau_c if i == 0 else unit(delayed[i - 1])
    return M


def loop_poles(params: SystemParams, pd: PDParams | PDClosed, timing: LoopTiming,
               environment: EnvironmentTermination = _LOCKED, f_m: float = 0.0) -> np.ndarray:
    """Return the poles (z-plane) of the sampled loop closed by ``environment``."""
    return np.linalg.eigvals(_loop_matrix(params, pd, timing, environment, f_m))


def _worst(params, pd, timing, terminations, f_m):
    """Return (|z|, pole, termination) of the pole farthest from the origin over the cases."""
    best = None
    for env in terminations:
        lam = loop_poles(params, pd, timing, env, f_m)
        i = int(np.argmax(np.abs(lam)))
        if best is None or abs(lam[i]) > best[0]:
            best = (float(abs(lam[i])), complex(lam[i]), env)
    return best


def _stable(params, pd, timing, terminations, f_m) -> bool:
    return _worst(params, pd, timing, terminations, f_m)[0] <= 1.0 + _UNIT_TOL


def stable_omega_q(params: SystemParams, pd: PDParams | PDClosed, timing: LoopTiming, *,
                   terminations: tuple[EnvironmentTermination, ...] = _TERMINATIONS,
                   f_m: float = 0.0, omega_q_T: tuple[float, float] = (1e-4, 1e2),
                   rtol: float = 1e-9) -> tuple[float, float] | None:
    """Return the run of stable omega_q [rad/s] nearest the set's own, the others fixed.

    A log grid of omega_q T over ``omega_q_T`` (10 points per decade) with the set's own value,
    each end of the stable run refined by bisection in log omega_q to ``rtol``. Returns
    (low, high): ``low`` is 0 when the run starts at the grid's start (omega_q -> 0 turns the
    observer off), ``high`` inf when it reaches the grid's end; None: no grid value is stable
    (the PD alone is unstable).
    """
    T = timing.period
    lo, hi = omega_q_T
    n = int(round(10 * math.log10(hi / lo))) + 1
    grid = sorted({*np.geomspace(lo / T, hi / T, n).tolist(), params.omega_q})

    def ok(omega_q: float) -> bool:
        return _stable(replace(params, omega_q=omega_q), pd, timing, terminations, f_m)

    run = passing_run(ok, grid, rtol, near=params.omega_q)
    if run is None:
        return None
    low = 0.0 if run.low is None else run.low
    high = math.inf if run.high is None else run.high
    return low, high


def free_end_bound(params: SystemParams, timing: LoopTiming) -> tuple[float, str] | None:
    """Return the closed-form bound on J_r omega_q T [kg m^2] of the module docstring and its text.

    Spring end free, velocity given, f_r = 0: 2 J_m without delay; with d ticks of delay
    2 sin(pi / (4 d + 2)) J_m when the observer integrates its own command (J_m at d = 1), and
    (2 - exp(-omega_q T)) J_m at d = 1 when it integrates the applied torque. None where no
    closed form is derived (estimated velocity, applied torque with d > 1).
    """
    if timing.velocity != 'given':
        return None
    if not timing.delay:
        return 2.0 * params.J_m, '2 J_m'
    if timing.observer_torque == 'command':
        if timing.delay == 1:
            return params.J_m, 'J_m'
        factor = 2.0 * math.sin(math.pi / (4 * timing.delay + 2))
        return factor * params.J_m, f'2 sin(pi/{4 * timing.delay + 2}) J_m'
    if timing.delay == 1:
        return ((2.0 - math.exp(-params.omega_q * timing.period)) * params.J_m,
                '(2 - exp(-omega_q T)) J_m')
    return None


def free_end_omega_q(params: SystemParams, timing: LoopTiming) -> float | None:
    """Return the omega_q [rad/s] at which J_r omega_q T reaches :func:`free_end_bound`.

    The applied-torque bound depends on omega_q itself: x = omega_q T solves
    (J_r / J_m) x = 2 - exp(-x), whose left side minus right side is convex and negative at
    x = 0, so Newton's method from x = 2 J_m / J_r (where it is positive) falls onto the one
    root monotonically.
    """
    bound = free_end_bound(params, timing)
    if bound is None:
        return None
    T = timing.period
    if not (timing.delay == 1 and timing.observer_torque == 'applied'):
        return bound[0] / (params.J_r * T)
    r = params.J_r / params.J_m
    x = 2.0 / r
    for _ in range(60):
        step = (r * x - 2.0 + math.exp(-x)) / (r - math.exp(-x))
        x -= step
        if abs(step) <= 1e-15 * x:
            break
    return x / T


def _bound_text(params: SystemParams, timing: LoopTiming) -> str:
    """Return the free-end bound and this set's J_r omega_q T as text ('' without a bound)."""
    bound = free_end_bound(params, timing)
    if bound is None:
        return ''
    c = params.J_r * params.omega_q * timing.period
    limit, text = bound
    if c < limit:
        return (f'J_r omega_q T = {c:.4g} < {text} = {limit:.4g} kg m^2 holds: the PD and the '
                'spring make it unstable at this rate')
    return (f'the loop needs J_r omega_q T < {text}: {c:.4g} >= {limit:.4g} kg m^2, i.e. '
            f'omega_q < ~{free_end_omega_q(params, timing):.4g} rad/s at J_r = '
            f'{params.J_r:g} kg m^2')


@dataclass(frozen=True)
class LoopStability:
    """Verdict of :func:`loop_stability`: the loop's worst pole and where it occurs."""

    stable: bool
    timing: LoopTiming
    pole: complex  # the pole of largest |z| over the terminations
    termination: str  # the termination it occurs with
    reason: str  # one line: the pole and the bound when unstable, else a summary

    @property
    def radius(self) -> float:
        """|z| of the worst pole (the loop's spectral radius)."""
        return abs(self.pole)


def _format(c: complex) -> str:
    """Return a pole as '-549' or '0.5 + 23.44j' (parts at rounding level as 0)."""
    tol = 1e-9 * max(abs(c), 1.0)
    re = 0.0 if abs(c.real) <= tol else c.real
    im = 0.0 if abs(c.imag) <= tol else c.imag
    if im == 0.0:
        return f'{re:.6g}'
    return f'{re:.6g} {"+" if im > 0 else "-"} {abs(im):.6g}j'


def loop_stability(params: SystemParams, pd: PDParams | PDClosed, timing: LoopTiming, *,
                   f_m: float = 0.0,
                   terminations: tuple[EnvironmentTermination, ...] = _TERMINATIONS
                   ) -> LoopStability:
    """Judge the sampled loop under ``terminations`` (free and locked); see the module docstring.

    About 0.3 ms per termination: the reason gives the closed-form bound, not a search
    (:func:`stable_omega_q` is the exact range, some 100 times slower), so that a parameter
    callback that refuses a set does not starve the loop it runs beside.
    """
    radius, pole, env = _worst(params, pd, timing, terminations, f_m)
    stable = radius <= 1.0 + _UNIT_TOL
    where = env.describe()
    if stable:
        reason = (f'sampled loop stable at {timing.describe()}: largest pole |z| = '
                  f'{radius:.6g} ({where})')
    else:
        parts = [f'sampled loop unstable at {timing.describe()}: pole at z = {_format(pole)} '
                 f'(|z| = {radius:.6g} > 1) with the {where}', _bound_text(params, timing)]
        reason = '; '.join(p for p in parts if p)
    return LoopStability(stable, timing, pole, where, reason)
