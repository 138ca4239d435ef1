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
:class:`ControlOpen`, :class:`PDClosed`, :class:`FrictionFree`, :class:`FrictionViscous`),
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

API (all SI units), one module per section of the derivation:

- :mod:`.terminations`: :class:`SystemParams`, the terminations, :class:`Case`,
  :class:`Sampling` and :func:`standard_cases` (the cases the command and the guard check);
- :mod:`.statespace`: the state-space assembly of eqs. (1)-(2), continuous and sampled-data
  (:func:`observer_discrete_ss`);
- :mod:`.port`: :func:`port_model` builds a :class:`PortModel`; :func:`positivity` is the exact
  sign test;
- :mod:`.verdicts`: :func:`check_port` returns a :class:`PortVerdict`, :func:`jr_margin` the
  smallest J_r that keeps a port passive, :func:`is_passive` the decision alone;
- :mod:`.stability`: :func:`loop_stability`, the stability of the sampled loop the controller
  runs (:class:`LoopTiming`: period, delay, observer torque, velocity source) with the spring
  end free and the environment locked, the closed-form bound :func:`free_end_bound` and the
  exact stable omega_q range :func:`stable_omega_q`;
- :mod:`.scan`: :func:`~.scan.passing_run`, the log-grid scan and bisection behind
  :func:`jr_margin` and :func:`stable_omega_q`;
- :mod:`.guard`: :func:`check_mrfob_parameters`, the small fast entry point of the runtime
  guard, :func:`sampled_guard_cases`, and :func:`guard`, the guard's rule (an unstable sampled
  loop is refused, continuous time decides passivity, sampled data warns) as one
  :class:`GuardVerdict`.
"""

from __future__ import annotations

from .guard import check_mrfob_parameters, guard, GuardVerdict, Report, sampled_guard_cases
from .net_friction import check_net_friction, net_friction_tf, NetFrictionVerdict
from .port import port_model, PortModel, Positivity, positivity
from .stability import (
    free_end_bound,
    free_end_omega_q,
    loop_poles,
    loop_stability,
    LoopStability,
    LoopTiming,
    OBSERVER_TORQUES,
    stable_omega_q,
)
from .statespace import observer_discrete_ss
from .terminations import (
    Case,
    ControlOpen,
    ControlTermination,
    EnvironmentImpedance,
    EnvironmentLocked,
    EnvironmentTermination,
    FrictionFree,
    FrictionTermination,
    FrictionViscous,
    PDClosed,
    PORTS,
    Sampling,
    SpringEndFree,
    standard_cases,
    SystemParams,
)
from .verdicts import check_port, is_passive, jr_margin, JrMargin, PortVerdict

__all__ = [
    'OBSERVER_TORQUES',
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
    'GuardVerdict',
    'JrMargin',
    'LoopStability',
    'LoopTiming',
    'NetFrictionVerdict',
    'PDClosed',
    'PortModel',
    'PortVerdict',
    'Positivity',
    'Report',
    'Sampling',
    'SpringEndFree',
    'SystemParams',
    'check_mrfob_parameters',
    'check_net_friction',
    'check_port',
    'free_end_bound',
    'free_end_omega_q',
    'guard',
    'is_passive',
    'jr_margin',
    'loop_poles',
    'loop_stability',
    'net_friction_tf',
    'observer_discrete_ss',
    'port_model',
    'positivity',
    'sampled_guard_cases',
    'stable_omega_q',
    'standard_cases',
]
