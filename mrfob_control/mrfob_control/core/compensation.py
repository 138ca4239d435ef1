"""Force controller = PD + a friction compensation selectable by name.

    tau_m = sat(u + tau_frc_hat),   u = tau_ref + P tau_err + D d_f(tau_err)   (see :mod:`pd`)

(or - D d_f(tau_e) with the derivative on the measurement, ``PDParams.derivative_on``, for
every compensation below).

Compensations (``COMPENSATIONS``):

- ``'none'``:  tau_frc_hat = 0 (PD only).
- ``'model'``: model-based feed-forward with the static model of eq. (21) and identified
  parameters (Table I validation column by default), using the simulator's regularised sign:
  tau_frc_hat = g(theta_dot) sgn_eps(theta_dot) + f_m theta_dot
  (:func:`mrfob_control.core.friction.static_friction_model`).
- ``'mrfob'``: the MR-FOB of eq. (2) (:mod:`observer`), parameters J_r, f_r, omega_q.
- ``'dob'``:   conventional DOB with nominal inertia J_n = J_r field, input tau_m only.

theta_dot is the measured velocity when given (``velocity='given'`` and a value passed) and is
otherwise estimated from theta by :mod:`velocity`. The whole step is one jitted kernel,
:func:`controller_step`, which the offline runner calls in its loop and
:class:`ForceController` calls once per ``update``: offline and node paths share the code.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math

from numba import njit
import numpy as np

from mrfob_control.core.filters import lowpass_difference_step, N_FILTER_STATE
from mrfob_control.core.observer import (
    N_OBSERVER_STATE,
    observer_advance,
    observer_commit,
    observer_hold,
    observer_output,
    observer_reset_to,
    observer_retune,
)
from mrfob_control.core.pd import N_PD_STATE, PDParams, pd_step
from mrfob_control.core.velocity import VelocityParams
from mrfob_control.core.limits import saturate
from mrfob_control.core.friction import StribeckFriction, static_friction_model
from mrfob_control.core.table_i import reference_inertia, TABLE_I
from mrfob_control.core.validation import choice, quantity, validate_fields

__all__ = [
    'COMPENSATIONS',
    'N_JOINT_INPUTS',
    'CommandHold',
    'VELOCITY_SOURCES',
    'ControllerParams',
    'ForceController',
    'controller_hold',
    'controller_retune',
    'controller_step',
    'controller_step_joints',
    'gain_scale',
]

COMPENSATIONS = ('none', 'model', 'mrfob', 'dob')
VELOCITY_SOURCES = ('given', 'estimated')
COMP_NONE, COMP_MODEL, COMP_MRFOB, COMP_DOB = 0, 1, 2, 3

# Controller parameter vector layout.
C_P, C_D, C_OMEGA_D, C_COMP, C_J_R, C_F_R, C_OMEGA_Q, C_TAU_MAX = 0, 1, 2, 3, 4, 5, 6, 7
C_VEL_EST, C_OMEGA_V, C_M_F_M, C_M_F_C, C_M_F_S, C_M_V_S, C_M_V_EPS = 8, 9, 10, 11, 12, 13, 14
C_TAU_RATE, C_D_MEAS = 15, 16
N_CTRL_PARAMS = 17

# Controller state vector layout.
S_PD = 0  # PD derivative filter (N_PD_STATE)
S_VEL = S_PD + N_PD_STATE  # velocity estimator filter (N_FILTER_STATE)
S_OBS = S_VEL + N_FILTER_STATE  # observer (N_OBSERVER_STATE)
S_U = S_OBS + N_OBSERVER_STATE  # outputs of the last step: u, tau_frc_hat, tau_m, theta_dot
S_HAT, S_TAU_M, S_THETA_DOT = S_U + 1, S_U + 2, S_U + 3
# 1 - s of the last tick's gain scale s (controller_step_joints; 0: full gains, so that a
# zeroed state means an unscaled controller).
S_GAIN_CUT = S_U + 4
N_CTRL_STATE = S_U + 5


@dataclass(frozen=True)
class ControllerParams:
    """Parameters of the force controller; validated on construction (rules on the fields)."""

    compensation: str = choice('mrfob', COMPENSATIONS, 'friction compensation')
    pd: PDParams = field(default_factory=PDParams)  # PD gains
    J_r: float = quantity(reference_inertia(), 'kg m^2', 'MR-FOB reference inertia J_r (DOB: '
                          'nominal inertia J_n)', gt=0.0)
    f_r: float = quantity(0.0, 'N m s/rad', 'MR-FOB reference viscous friction f_r', ge=0.0)
    omega_q: float = quantity(TABLE_I['validation']['omega_q'], 'rad/s', 'observer low-pass '
                              'cut-off omega_q (not Hz; 20 Hz = 125.66 rad/s)', gt=0.0)
    model: StribeckFriction = field(default_factory=StribeckFriction)  # 'model' compensation
    velocity: str = choice('given', VELOCITY_SOURCES, "theta' source: given (the actuator's "
                           'theta_dot) or estimated from theta')
    velocity_params: VelocityParams = field(default_factory=VelocityParams)  # estimator
    tau_max: float = quantity(math.inf, 'N m', 'clamp of the commanded torque |tau_m|',
                              gt=0.0, allow_inf=True)
    tau_rate_max: float = quantity(math.inf, 'N m/s', 'largest change of the command per '
                                   'second |d tau_m/dt| (inf: no limit)', gt=0.0,
                                   allow_inf=True)

    def __post_init__(self) -> None:
        """Validate names and values (ValueError naming the field and the rule)."""
        validate_fields(self)
        for name, cls in (('pd', PDParams), ('model', StribeckFriction),
                          ('velocity_params', VelocityParams)):
            if not isinstance(getattr(self, name), cls):
                msg = f'{name} must be a {cls.__name__}, got {getattr(self, name)!r}'
                raise ValueError(msg)

    def with_gains_scaled(self, s: float) -> ControllerParams:
        """Return these parameters with P, D and omega_q times s (see :func:`gain_scale`)."""
        return replace(self, omega_q=self.omega_q * s,
                       pd=replace(self.pd, P=self.pd.P * s, D=self.pd.D * s))

    def as_array(self) -> np.ndarray:
        """Return the parameter vector of :func:`controller_step`."""
        p = np.zeros(N_CTRL_PARAMS)
        p[C_P], p[C_D], p[C_OMEGA_D] = self.pd.P, self.pd.D, self.pd.omega_d
        p[C_COMP] = COMPENSATIONS.index(self.compensation)
        p[C_J_R], p[C_F_R], p[C_OMEGA_Q], p[C_TAU_MAX] = self.J_r, self.f_r, self.omega_q, \
            self.tau_max
        p[C_VEL_EST] = 1.0 if self.velocity == 'estimated' else 0.0
        p[C_OMEGA_V] = self.velocity_params.omega_v
        m = self.model
        p[C_M_F_M], p[C_M_F_C], p[C_M_F_S], p[C_M_V_S], p[C_M_V_EPS] = (
            m.f_m, m.f_c, m.f_s, m.v_s, m.v_eps)
        p[C_TAU_RATE] = self.tau_rate_max
        p[C_D_MEAS] = 1.0 if self.pd.derivative_on == 'measurement' else 0.0
        return p


@njit(cache=True)
def controller_step(cp, cs, tau_ref, tau_e, theta, theta_dot, has_theta_dot, dt, tau_applied,
                    use_applied, dt_sample):
    """One controller tick: return tau_m [N m]; outputs stored in ``cs[S_U:S_THETA_DOT+1]``.

    cp: parameter vector (:meth:`ControllerParams.as_array`), cs: state vector (zeros at start).
    tau_ref, tau_e [N m]; theta [rad]; theta_dot [rad/s] used if has_theta_dot and the
    velocity source is 'given'; dt [s] the time since the previous tick (the controller period
    at a fixed rate); tau_applied [N m] the torque the actuator applied since then, which
    replaces the last command in the observer when ``use_applied`` (see :mod:`observer`);
    dt_sample [s] the time between the measurements of this tick and of the previous one (the
    period, or dt, where ticks and samples go together). The observer and the velocity
    estimator run on dt_sample: they integrate and difference the measurements, and a tick
    that found no new measurement (dt_sample ~ 0) changes neither. The PD differences tau_e
    over dt_sample and tau_ref over dt (:mod:`pd`); its derivative filter and the rate limit
    run on dt: the reference and the command live on wall time, and a reference step's
    derivative kick must decay in time, not wait for the next sample (on dt_sample it held
    25 N m until the next state came, and saturated tau_m).
    """
    v_est = lowpass_difference_step(cs, S_VEL, theta, cp[C_OMEGA_V], dt_sample)
    v = theta_dot if (has_theta_dot and cp[C_VEL_EST] == 0.0) else v_est
    u = pd_step(cs, S_PD, cp[C_P], cp[C_D], cp[C_OMEGA_D], cp[C_D_MEAS] != 0.0, tau_ref,
                tau_e, dt, dt_sample)
    comp = int(cp[C_COMP])
    if comp == COMP_MODEL:
        hat = static_friction_model(v, cp[C_M_F_M], cp[C_M_F_C], cp[C_M_F_S], cp[C_M_V_S],
                                    cp[C_M_V_EPS])
    elif comp == COMP_MRFOB or comp == COMP_DOB:
        observer_advance(cs, S_OBS, dt_sample, tau_applied, use_applied)
        hat = observer_output(cs, S_OBS, cp[C_J_R], cp[C_OMEGA_Q], v)
    else:
        hat = 0.0
    tau_m = saturate(u + hat, cp[C_TAU_MAX])
    if cp[C_TAU_RATE] < math.inf:
        # Rate limit |d tau_m / dt| (a step would trip a robot's torque reflexes); the
        # observer then sees the limited command it really sent.
        step = cp[C_TAU_RATE] * dt
        change = tau_m - cs[S_TAU_M]
        if change > step:
            tau_m = cs[S_TAU_M] + step
        elif change < -step:
            tau_m = cs[S_TAU_M] - step
    if comp == COMP_MRFOB:
        observer_commit(cs, S_OBS, cp[C_J_R], cp[C_F_R], cp[C_OMEGA_Q], tau_m, tau_e, v)
    elif comp == COMP_DOB:
        observer_commit(cs, S_OBS, cp[C_J_R], 0.0, cp[C_OMEGA_Q], tau_m, 0.0, v)
    else:
        cs[S_OBS + 1] = v
    cs[S_U] = u
    cs[S_HAT] = hat
    cs[S_TAU_M] = tau_m
    cs[S_THETA_DOT] = v
    return tau_m


@njit(cache=True)
def controller_retune(cs, cp_old, cp_new):
    """Carry the controller state over a parameter change without a jump of tau_m.

    The observer is re-initialised (:mod:`observer`); the PD's derivative filter keeps its
    state, which makes a change of the gains or of ``derivative_on`` bumpless (:mod:`pd`).
    """
    old_obs = cp_old[C_COMP] == COMP_MRFOB or cp_old[C_COMP] == COMP_DOB
    new_obs = cp_new[C_COMP] == COMP_MRFOB or cp_new[C_COMP] == COMP_DOB
    # The last output used omega_q scaled by s (controller_step_joints); so does the next.
    s = 1.0 - cs[S_GAIN_CUT]
    if old_obs and new_obs:
        observer_retune(cs, S_OBS, cp_old[C_J_R], cp_old[C_OMEGA_Q] * s, cp_new[C_J_R],
                        cp_new[C_OMEGA_Q] * s)
    elif new_obs:
        # Switching an observer in: start with tau_frc_hat = 0 at the last velocity seen.
        observer_reset_to(cs, S_OBS, cp_new[C_J_R] * cp_new[C_OMEGA_Q] * s * cs[S_OBS + 1])


@njit(cache=True)
def controller_hold(cs):
    """Skip a tick (stale input, 0 N m commanded): the observer drops its pending update."""
    observer_hold(cs, S_OBS)
    cs[S_TAU_M] = 0.0


def gain_scale(dt, interval):
    """Return the scale s of P, D and omega_q for ticks dt [s] apart.

    s = min(1, interval / dt): full gains up to ``interval`` [s] between ticks, then gains
    that fall as 1/dt (``interval`` <= 0: always 1). A loop that samples and holds every dt
    with a transport delay has a sampled loop gain that grows with dt, and the bound is a
    time, not a number of periods: with the Fig. 7 plant, a one-sample delay and the paper's
    gains, PD is unstable at dt = 10 ms and PD + MR-FOB (J_r omega_q theta' is a velocity
    feedback of 19 N m s/rad) at 6 ms; with s of ``interval`` = 2 ms every controller of the
    scenario stays stable up to 40 ms, the loop tending to the stable feed-forward
    u = tau_ref (``benchmarks/sampled_rate.py``; docs/realtime.md, "A starved controller").
    """
    if interval <= 0.0 or dt <= interval:
        return 1.0
    return interval / dt


class CommandHold:
    """How long the commands are held on average: what :func:`gain_scale` is given.

    The time-weighted mean of the recent intervals dt_i between ticks, sum(w dt^2) / sum(w dt)
    with weights decaying as exp(-t / memory): the mean age of the command the plant sees at
    a random instant, doubled. A loop's stability depends on the hold it runs under over many
    samples, not on its longest interval: a starved loop that ticks in bursts (a 15 ms gap,
    then ticks 0.3 ms apart whose last command is held through the next gap) runs under
    about the gap, one late tick among punctual ones barely moves it. Starts as if it had
    ticked every ``period`` for a while.
    """

    def __init__(self, period: float, memory: float = 0.1) -> None:
        self.memory = float(memory)
        self._sums = [self.memory * period * period, self.memory * period]

    def update(self, dt: float) -> float:
        """Add one interval dt [s] (> 0); return the hold [s]."""
        sums, decay = self._sums, math.exp(-dt / self.memory)
        sums[0] = decay * sums[0] + dt * dt
        sums[1] = decay * sums[1] + dt
        return sums[0] / sums[1]


@njit(cache=True)
def _scaled(cp, cs, s):
    """Return ``cp`` scaled as ControllerParams.with_gains_scaled(s); carry the observer over."""
    s_last = 1.0 - cs[S_GAIN_CUT]
    comp = cp[C_COMP]
    if s != s_last and (comp == COMP_MRFOB or comp == COMP_DOB):
        observer_retune(cs, S_OBS, cp[C_J_R], cp[C_OMEGA_Q] * s_last, cp[C_J_R],
                        cp[C_OMEGA_Q] * s)
    cs[S_GAIN_CUT] = 1.0 - s
    out = cp.copy()
    out[C_P] *= s
    out[C_D] *= s
    out[C_OMEGA_Q] *= s
    return out


# Input columns of controller_step_joints: one row per joint.
I_TAU_REF, I_TAU_E, I_THETA, I_THETA_DOT, I_APPLIED, I_USE_APPLIED, I_VALID, I_DT = range(8)
I_DT_SAMPLE, I_RESUME, I_GAIN_CUT = 8, 9, 10
N_JOINT_INPUTS = 11


@njit(cache=True)
def controller_step_joints(cp, cs, inputs, has_theta_dot, out):
    """One tick of N independent joint controllers in one call; tau_m into ``out`` [N m].

    Row i of cp, cs and ``inputs`` belongs to joint i; the input columns (``I_*``) are
    tau_ref, tau_e [N m], theta [rad], theta_dot [rad/s], tau_applied [N m], use_applied and
    valid (0/1), dt [s] (the time since that joint's last update), dt_sample [s] (the time
    between the measurements of that update and of the last) and resume (0/1), as the
    arguments of
    :func:`controller_step` (one packed array: numba checks each argument's type on every
    call). A joint whose valid entry is 0 (its input is missing or broken this tick) commands
    0 N m and holds its observer; the others run as usual. ``resume``: the joint did not run
    for longer than its input may be stale (a controller starved of CPU), so its observer
    resumes as after a hold (bumplessly, see :mod:`observer`) instead of integrating the gap.
    ``gain_cut`` = 1 - s: this tick runs with P, D and omega_q scaled by s (0 < s <= 1; 0:
    full gains), see :func:`gain_scale`; a change of s from one tick to the next is bumpless
    for the observer (as a retune of omega_q).
    """
    for i in range(cp.shape[0]):
        row = inputs[i]
        if row[I_VALID] != 0.0:
            if row[I_RESUME] != 0.0:
                observer_hold(cs[i], S_OBS)
            cpi = cp[i]
            if row[I_GAIN_CUT] != 0.0 or cs[i, S_GAIN_CUT] != 0.0:
                cpi = _scaled(cp[i], cs[i], 1.0 - row[I_GAIN_CUT])
            out[i] = controller_step(cpi, cs[i], row[I_TAU_REF], row[I_TAU_E], row[I_THETA],
                                     row[I_THETA_DOT], has_theta_dot, row[I_DT],
                                     row[I_APPLIED], row[I_USE_APPLIED] != 0.0,
                                     row[I_DT_SAMPLE])
        else:
            controller_hold(cs[i])
            out[i] = 0.0


class ForceController:
    """PD + selectable compensation, one step at a time.

    ``update(tau_ref, tau_e, theta, theta_dot_or_None, dt) -> tau_m`` [N m]; after a call,
    :attr:`u`, :attr:`tau_frc_hat`, :attr:`tau_m` [N m] and :attr:`theta_dot` [rad/s] (the
    velocity used) describe that step.
    """

    def __init__(self, params: ControllerParams | None = None) -> None:
        """Build the controller in its initial state (z = 0, filters empty)."""
        self.params = ControllerParams() if params is None else params
        self._cp = self.params.as_array()
        self._cs = np.zeros(N_CTRL_STATE)
        # Compile (or load from the numba cache) the kernel now on a scratch state, not in the
        # first real-time tick.
        controller_step(self._cp, np.zeros(N_CTRL_STATE), 0.0, 0.0, 0.0, 0.0, False, 1.0, 0.0,
                        False, 1.0)

    def reset(self) -> None:
        """Return all filters and the observer to their initial state."""
        self._cs[:] = 0.0

    def set_params(self, params: ControllerParams | None = None, **changes) -> None:
        """Replace parameters (ControllerParams or field=value); observer change is bumpless.

        Changing J_r, f_r or omega_q keeps tau_m continuous (contract re-initialisation of z);
        switching an observer in starts it at tau_frc_hat = 0 for the last velocity seen;
        the PD keeps its derivative filter (a switch of ``pd.derivative_on`` is bumpless).
        """
        new = replace(self.params if params is None else params, **changes)
        cp_new = new.as_array()
        controller_retune(self._cs, self._cp, cp_new)
        self.params, self._cp = new, cp_new

    def update(self, tau_ref: float, tau_e: float, theta: float, theta_dot: float | None,
               dt: float, tau_applied: float | None = None) -> float:
        """Return tau_m [N m] for tau_ref, tau_e [N m], theta [rad], theta_dot [rad/s] or None.

        dt [s] is the time since the previous call (the controller period at a fixed rate);
        ``tau_applied`` [N m], when given, is the torque the actuator applied since then
        instead of the last command (it clamped, timed out or lost its environment).
        """
        if not dt > 0.0:
            msg = f'dt = {dt} s must be > 0'
            raise ValueError(msg)
        has = theta_dot is not None
        use = tau_applied is not None
        return controller_step(self._cp, self._cs, float(tau_ref), float(tau_e), float(theta),
                               float(theta_dot) if has else 0.0, has, float(dt),
                               float(tau_applied) if use else 0.0, use, float(dt))

    def hold(self) -> None:
        """Skip a tick (no input to use): the observer keeps z and drops its pending update."""
        controller_hold(self._cs)

    @property
    def u(self) -> float:
        """PD output u of the last step [N m]."""
        return float(self._cs[S_U])

    @property
    def tau_frc_hat(self) -> float:
        """Friction (or DOB disturbance) estimate of the last step [N m]."""
        return float(self._cs[S_HAT])

    @property
    def tau_m(self) -> float:
        """Motor torque command of the last step [N m]."""
        return float(self._cs[S_TAU_M])

    @property
    def theta_dot(self) -> float:
        """Velocity used in the last step (given or estimated) [rad/s]."""
        return float(self._cs[S_THETA_DOT])
