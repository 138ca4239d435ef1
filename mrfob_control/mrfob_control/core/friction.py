"""Friction models of the actuator: viscous, Coulomb, static Stribeck (eq. 21), LuGre (eq. 18).

One place for each model: the simulator (truth) and the model-based compensator of the control
core both call the jitted kernels defined here.

Models (theta_dot [rad/s], torques [N m])

- viscous:   tau_frc = f_m theta_dot
- Coulomb:   tau_frc = f_c sgn(theta_dot)
- Stribeck, paper eq. (21):
  tau_frc = g(theta_dot) sgn(theta_dot) + f_m theta_dot,
  g(v) = f_c + (f_s - f_c) exp(-(v / v_s)^2)
- LuGre, paper eq. (18), bristle deflection z [rad]:
  tau_frc = sigma_0 z + sigma_1 z_dot + f_m theta_dot,
  z_dot = theta_dot - sigma_0 |theta_dot| z / g(theta_dot)

Sticking with a fixed-step integrator (Coulomb and Stribeck models)
-------------------------------------------------------------------
The sgn() of eq. (21) is discontinuous at theta_dot = 0; integrated as is by fixed-step RK4 the
velocity chatters around zero and the motor creeps instead of sticking. A plain regularised sign
(a steep slope through zero) removes the chatter but not the creep: under a constant load below
stiction the motor slides at a velocity of the order of the regularisation width, i.e. it drifts.
The simulator therefore uses a regularised sign *plus* a Karnopp-style stick term:

    sgn_eps(v) = clip(v / v_eps, -1, 1),     w = min(|v| / v_eps, 1)
    tau_frc    = g(v) sgn_eps(v) + f_m v + (1 - w) clip(tau_app - f_m v, -g(v), g(v))

where tau_app = tau_m - tau_e is the torque applied to the motor by everything but friction.
For |v| >= v_eps this is exactly eq. (21). At v = 0 friction equals the applied torque as long as
|tau_app| <= g(0) = f_s, so the acceleration is exactly zero: the motor sticks without creep. The
law is continuous (Lipschitz) in v and tau_app, so RK4 keeps its order and does not chatter; its
slope near zero is at most ~2 f_s / v_eps, so RK4 with step h stays well inside its stability
limit when h * 2 f_s / (v_eps * J_m) << 2.8 (Table I, h = 1e-4 s, v_eps = 1e-3 rad/s: 0.63).
The model-based compensator uses the same regularised sign without the stick term (it cannot
know tau_app of the real plant): tau_model = g(v) sgn_eps(v) + f_m v. ``v_eps = 0`` selects the
ideal sgn() of eq. (21) (exact point-wise checks; not meant for integration).

LuGre needs no such treatment: its bristle state z makes the friction a continuous function of
the state, and sticking appears as elastic pre-sliding.

Presets
-------
``friction_from_preset(model, preset)`` builds a model from a column of the paper's Table I
(:mod:`mrfob_control.core.table_i`).
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from typing import ClassVar

from numba import njit
import numpy as np

from mrfob_control.core.table_i import TABLE_I
from mrfob_control.core.validation import quantity, validate_fields

__all__ = [
    'CODE_COULOMB',
    'CODE_LUGRE',
    'CODE_NONE',
    'CODE_STRIBECK',
    'CODE_VISCOUS',
    'DEFAULT_V_EPS',
    'FRICTION_MODELS',
    'CoulombFriction',
    'LuGreFriction',
    'NoFriction',
    'StribeckFriction',
    'ViscousFriction',
    'friction_from_preset',
    'friction_state_derivative',
    'friction_torque',
    'lugre_torque',
    'lugre_z_dot',
    'regularised_sign',
    'static_friction_model',
    'static_friction_plant',
    'stribeck_curve',
]

# Model codes used by the jitted kernels.
CODE_NONE = 0
CODE_VISCOUS = 1
CODE_COULOMB = 2
CODE_STRIBECK = 3
CODE_LUGRE = 4

# Layout of the parameter vector passed to the kernels.
P_F_M = 0  # viscous coefficient f_m [N m s/rad]
P_F_C = 1  # Coulomb level f_c [N m]
P_F_S = 2  # stiction level f_s [N m]
P_V_S = 3  # Stribeck velocity v_s [rad/s]
P_V_EPS = 4  # regularisation width of sgn [rad/s]
P_SIGMA_0 = 5  # bristle stiffness sigma_0 [N m/rad]
P_SIGMA_1 = 6  # bristle damping sigma_1 [N m s/rad]
N_PARAMS = 7

DEFAULT_V_EPS = 1.0e-3  # regularisation width of sgn(theta_dot) [rad/s]

# Defaults of the model classes: Table I columns (simulation: LuGre; validation: eq. 21).
_SIM = TABLE_I['simulation']
_VAL = TABLE_I['validation']


# The fields the models share, declared once (default from a Table I column, unit, rule).
def _f_m(col):
    return quantity(col['f_m'], 'N m s/rad', 'viscous friction f_m', ge=0.0)


def _f_c(col):
    return quantity(col['f_c'], 'N m', 'Coulomb friction f_c', ge=0.0)


def _f_s(col):
    return quantity(col['f_s'], 'N m', 'stiction f_s', ge=0.0)


def _v_s(col):
    return quantity(col['v_s'], 'rad/s', 'Stribeck velocity v_s', gt=0.0)


def _v_eps():
    return quantity(DEFAULT_V_EPS, 'rad/s', 'regularisation width of sgn(theta_dot) '
                    '(0: the ideal sgn of eq. 21)', ge=0.0)

# --------------------------------------------------------------------------------------------
# Jitted kernels (scalars in, scalar out). Shared by the simulator and the control core.
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def regularised_sign(v, v_eps):
    """Return sgn_eps(v) = clip(v / v_eps, -1, 1); the ideal sgn(v) if ``v_eps <= 0``."""
    if v_eps <= 0.0:
        if v > 0.0:
            return 1.0
        if v < 0.0:
            return -1.0
        return 0.0
    s = v / v_eps
    if s > 1.0:
        return 1.0
    if s < -1.0:
        return -1.0
    return s


@njit(cache=True)
def stribeck_curve(v, f_c, f_s, v_s):
    """Return g(v) = f_c + (f_s - f_c) exp(-(v / v_s)^2) [N m] (eqs. 18 and 21)."""
    r = v / v_s
    return f_c + (f_s - f_c) * math.exp(-r * r)


@njit(cache=True)
def static_friction_model(v, f_m, f_c, f_s, v_s, v_eps):
    """Return the regularised eq. (21): g(v) sgn_eps(v) + f_m v [N m] (compensator model)."""
    return stribeck_curve(v, f_c, f_s, v_s) * regularised_sign(v, v_eps) + f_m * v


@njit(cache=True)
def static_friction_plant(v, tau_app, f_m, f_c, f_s, v_s, v_eps):
    """Return the simulated static friction [N m]: regularised eq. (21) plus the stick term.

    ``tau_app = tau_m - tau_e`` [N m] is the torque on the motor other than friction; see the
    module docstring for the law and why it is used.
    """
    g = stribeck_curve(v, f_c, f_s, v_s)
    out = g * regularised_sign(v, v_eps) + f_m * v
    if v_eps > 0.0:
        w = abs(v) / v_eps
        if w < 1.0:
            f_app = tau_app - f_m * v
            if f_app > g:
                f_app = g
            elif f_app < -g:
                f_app = -g
            out += (1.0 - w) * f_app
    return out


@njit(cache=True)
def lugre_z_dot(v, z, sigma_0, f_c, f_s, v_s):
    """Return the LuGre bristle rate z_dot = v - sigma_0 |v| z / g(v) [rad/s] (eq. 18)."""
    return v - sigma_0 * abs(v) * z / stribeck_curve(v, f_c, f_s, v_s)


@njit(cache=True)
def lugre_torque(v, z, sigma_0, sigma_1, f_m, f_c, f_s, v_s):
    """Return the LuGre torque sigma_0 z + sigma_1 z_dot + f_m v [N m] (eq. 18)."""
    return sigma_0 * z + sigma_1 * lugre_z_dot(v, z, sigma_0, f_c, f_s, v_s) + f_m * v


@njit(cache=True)
def friction_torque(code, p, v, z, tau_app):
    """Dispatch on the model ``code``: tau_frc [N m] at velocity v, bristle z, applied tau_app."""
    if code == CODE_NONE:
        return 0.0
    if code == CODE_VISCOUS:
        return p[P_F_M] * v
    if code == CODE_LUGRE:
        return lugre_torque(v, z, p[P_SIGMA_0], p[P_SIGMA_1], p[P_F_M], p[P_F_C], p[P_F_S],
                            p[P_V_S])
    return static_friction_plant(v, tau_app, p[P_F_M], p[P_F_C], p[P_F_S], p[P_V_S], p[P_V_EPS])


@njit(cache=True)
def friction_state_derivative(code, p, v, z):
    """Return the rate of the internal friction state (LuGre z_dot; 0 for static models)."""
    if code == CODE_LUGRE:
        return lugre_z_dot(v, z, p[P_SIGMA_0], p[P_F_C], p[P_F_S], p[P_V_S])
    return 0.0


@njit(cache=True)
def _friction_torque_array(code, p, v, z, tau_app):
    out = np.empty(v.shape[0])
    for i in range(v.shape[0]):
        out[i] = friction_torque(code, p, v[i], z[i], tau_app[i])
    return out


@njit(cache=True)
def _friction_state_derivative_array(code, p, v, z):
    out = np.empty(v.shape[0])
    for i in range(v.shape[0]):
        out[i] = friction_state_derivative(code, p, v[i], z[i])
    return out


# --------------------------------------------------------------------------------------------
# Parameter objects
# --------------------------------------------------------------------------------------------
class _FrictionBase:
    """Common Python interface: kernel code, parameter vector, vectorised evaluation."""

    code: ClassVar[int] = CODE_NONE
    # (field, P_* slot) pairs that as_array copies; the other slots stay 0. A plain class
    # attribute in the models (no annotation), so that it is not a dataclass pseudo-field.
    _slots: ClassVar[tuple[tuple[str, int], ...]] = ()

    def __post_init__(self) -> None:
        """Validate every field against its declared rule (ValueError naming the field)."""
        validate_fields(self)

    def as_array(self) -> np.ndarray:
        """Return the parameter vector the jitted kernels take (layout ``P_*``)."""
        p = np.zeros(N_PARAMS)
        for name, slot in self._slots:
            p[slot] = getattr(self, name)
        return p

    @functools.cached_property
    def _kernel_params(self) -> np.ndarray:
        # Built once: the models are frozen (a new one for every change).
        return self.as_array()

    def torque(self, theta_dot, z=0.0, tau_app=0.0):
        """Return tau_frc [N m] for theta_dot [rad/s] (scalar or array).

        ``z`` [rad] is the LuGre bristle deflection, ``tau_app`` [N m] the applied torque
        tau_m - tau_e used by the stick term of the static models (0: free motor).
        """
        if isinstance(theta_dot, float) and isinstance(z, float) and isinstance(tau_app, float):
            # Scalars (the simulated actuator's ground truth, every period): the same kernel
            # without the broadcasting, 5 % of a lockstep run's time through the array path.
            return friction_torque(self.code, self._kernel_params, theta_dot, z, tau_app)
        v, zz, ta = np.broadcast_arrays(np.asarray(theta_dot, dtype=float),
                                        np.asarray(z, dtype=float),
                                        np.asarray(tau_app, dtype=float))
        out = _friction_torque_array(self.code, self._kernel_params,
                                     np.ascontiguousarray(v.ravel()),
                                     np.ascontiguousarray(zz.ravel()),
                                     np.ascontiguousarray(ta.ravel())).reshape(v.shape)
        return float(out) if out.ndim == 0 else out

    def state_derivative(self, theta_dot, z):
        """Return the internal-state rate z_dot [rad/s] (LuGre; 0 for memoryless models)."""
        v, zz = np.broadcast_arrays(np.asarray(theta_dot, dtype=float),
                                    np.asarray(z, dtype=float))
        out = _friction_state_derivative_array(
            self.code, self._kernel_params, np.ascontiguousarray(v.ravel()),
            np.ascontiguousarray(zz.ravel())).reshape(v.shape)
        return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class NoFriction(_FrictionBase):
    """Frictionless actuator: tau_frc = 0."""

    code: ClassVar[int] = CODE_NONE


@dataclass(frozen=True)
class ViscousFriction(_FrictionBase):
    """Viscous friction tau_frc = f_m theta_dot."""

    f_m: float = _f_m(_SIM)
    code: ClassVar[int] = CODE_VISCOUS
    _slots = (('f_m', P_F_M),)


@dataclass(frozen=True)
class CoulombFriction(_FrictionBase):
    """Coulomb friction tau_frc = f_c sgn(theta_dot), with the stick handling of eq. (21)."""

    f_c: float = _f_c(_SIM)
    v_eps: float = _v_eps()
    code: ClassVar[int] = CODE_COULOMB

    def as_array(self) -> np.ndarray:
        """Return the kernel parameter vector (a Stribeck law with f_s = f_c, f_m = 0)."""
        p = np.zeros(N_PARAMS)
        p[P_F_C] = self.f_c
        p[P_F_S] = self.f_c
        p[P_V_S] = 1.0
        p[P_V_EPS] = self.v_eps
        return p


@dataclass(frozen=True)
class StribeckFriction(_FrictionBase):
    """Static friction of eq. (21): [f_c + (f_s - f_c) exp(-(v/v_s)^2)] sgn(v) + f_m v.

    Sticking: regularised sign plus stick term, see the module docstring.
    """

    f_c: float = _f_c(_VAL)
    f_s: float = _f_s(_VAL)
    v_s: float = _v_s(_VAL)
    f_m: float = _f_m(_VAL)
    v_eps: float = _v_eps()
    code: ClassVar[int] = CODE_STRIBECK
    _slots = (('f_m', P_F_M), ('f_c', P_F_C), ('f_s', P_F_S), ('v_s', P_V_S),
              ('v_eps', P_V_EPS))

    def model_torque(self, theta_dot):
        """Return the compensator's model g(v) sgn_eps(v) + f_m v [N m] (no stick term)."""
        v = np.asarray(theta_dot, dtype=float)
        f = np.vectorize(lambda x: static_friction_model(x, self.f_m, self.f_c, self.f_s,
                                                         self.v_s, self.v_eps), otypes=[float])
        out = f(v)
        return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class LuGreFriction(_FrictionBase):
    """LuGre friction of eq. (18) with bristle state z [rad].

    tau_frc = sigma_0 z + sigma_1 z_dot + f_m theta_dot,
    z_dot = theta_dot - sigma_0 |theta_dot| z / g(theta_dot).
    """

    sigma_0: float = quantity(_SIM['sigma_0'], 'N m/rad', 'LuGre bristle stiffness sigma_0',
                              gt=0.0)
    sigma_1: float = quantity(_SIM['sigma_1'], 'N m s/rad', 'LuGre bristle damping sigma_1',
                              ge=0.0)
    f_c: float = quantity(_SIM['f_c'], 'N m', 'Coulomb friction f_c (> 0: g > 0 in eq. 18)',
                          gt=0.0)
    f_s: float = _f_s(_SIM)
    v_s: float = _v_s(_SIM)
    f_m: float = _f_m(_SIM)
    code: ClassVar[int] = CODE_LUGRE
    _slots = (('f_m', P_F_M), ('f_c', P_F_C), ('f_s', P_F_S), ('v_s', P_V_S),
              ('sigma_0', P_SIGMA_0), ('sigma_1', P_SIGMA_1))


FRICTION_MODELS = ('none', 'viscous', 'coulomb', 'stribeck', 'lugre')


def friction_from_preset(model: str, preset: str = 'validation', **overrides: float):
    """Return a friction object of ``model`` (one of FRICTION_MODELS) with Table I values.

    ``preset`` is 'simulation' or 'validation' (Table I column); keyword overrides replace
    single values (e.g. ``v_eps=2e-3``). LuGre needs the 'simulation' column (sigma_0, sigma_1).
    """
    if preset not in TABLE_I:
        msg = f'preset {preset!r} is not one of {", ".join(TABLE_I)}'
        raise ValueError(msg)
    table = TABLE_I[preset]
    classes = {'none': NoFriction, 'viscous': ViscousFriction, 'coulomb': CoulombFriction,
               'stribeck': StribeckFriction, 'lugre': LuGreFriction}
    if model not in classes:
        msg = f'friction model {model!r} is not one of {", ".join(FRICTION_MODELS)}'
        raise ValueError(msg)
    cls = classes[model]
    names = [f for f in cls.__dataclass_fields__ if f != 'code']
    if model == 'lugre' and 'sigma_0' not in table:
        msg = f'LuGre needs sigma_0 and sigma_1, which Table I gives only for "simulation", ' \
              f'not {preset!r}'
        raise ValueError(msg)
    values = {n: table[n] for n in names if n in table}
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        msg = f'unknown {model} friction parameter(s): {", ".join(unknown)}'
        raise ValueError(msg)
    values.update(overrides)
    return cls(**values)
