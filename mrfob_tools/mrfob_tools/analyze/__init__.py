"""``analyze BAG [--out DIR]`` and ``compare BAG... [--out DIR]``: metrics and figures of runs.

Reads a bag of the mrfob nodes (no sourced ROS needed; a bag whose recorder was killed is
recovered up to its last chunk), aligns the signals at the controller ticks by header stamp,
splits the run into segments and reports per segment:

- RMSE of tau_err [N m] (``metrics.rmse``) over the ticks that have one (a tick with stale
  input and no actuator state has none; their number is reported);
- for step-like references (piecewise constant: tau_ref changes at < 1 % of the ticks):
  steady-state error [N m] (mean |.| over the steps), overshoot [%] (mean and max), settling
  time [s] into +-5 % (mean over settled steps), from :mod:`mrfob_tools.metrics`; a step
  starts at a change of tau_ref inside the segment (a segment cut mid-step does not count its
  first, partial step) and must last ``--min-step`` seconds;
- where the bag holds simulation ground truth (``sim_ground_truth``): the energies over the
  segment, E_frc = int theta_dot tau_frc dt from ``SimGroundTruth.e_frc`` and
  E_MR-FOB = sum_k tau_frc_hat[k] (theta[k+1] - theta[k]) (eqs. 19-20: tau_frc_hat is held
  over the period, theta from ``ActuatorState`` at the ticks, as the offline runner does;
  where theta is missing, theta_dot[k] (t[k+1] - t[k]) stands in), and min over the segment of
  eps_frc(t) - eps_frc(t0); the whole run reports min eps_frc counted from its start;
- the passivity verdict of the MR-FOB parameters in force (mode mrfob), from
  ``mrfob_control.core.passivity.guard`` (continuous-time, and sampled-data at the measured
  tick period), with J_m [kg m^2] and k [N m/rad] from ``--J_m``/``--k``
  (default Table I) unless the bag's /parameter_events carry them.

Segments start at environment changes (EnvironmentState j_e, d_e, k_e), at changes of the
controller parameters in force (ControllerState mode, j_r, f_r, omega_q) and at parameter
changes on /parameter_events (stamp of the event; an event that sets the value the parameter
has already, e.g. a request sent again, is no change); change points closer than ``--merge``
seconds are one boundary (at the latest of them, when the change took effect). A segment shows
the environment's first state in it (a real-time recording starts before the first
EnvironmentState); one first known in a later segment is listed in that segment's reason.

Writes into DIR (default ``<BAG>_analysis``): ``metrics.json``, ``metrics.md``, ``signals.csv``
(aligned signals at the ticks) and ``fig5.png``, ``fig7.png`` (and ``fig4.png`` with ground
truth), in the style of the paper's figures (:mod:`mrfob_tools.figures`). ``compare`` analyses
each bag into DIR/<label>/ and writes ``comparison.md``/``.json`` (one table) and
``fig7_compare.png`` (one panel per run, Fig. 7) and ``fig5_compare.png``.

Exit status: 0; 1 for bad input (not a bag, empty, truncated, no mrfob topics, missing ground
truth with ``--energy``), with a one-line error on stderr; 2 for bad arguments.

Modules: :mod:`.loading` (:func:`load_run`, :class:`Run`), :mod:`.segments` (:class:`Segment`,
the change points and the metrics), :mod:`.report` (:func:`analyze_bag` and its
:class:`RunReport`, :func:`compare_bags` and its :class:`CompareReport`, their Markdown, CSV,
JSON and figures), :mod:`.cli` (the two commands).
"""

from __future__ import annotations

from .cli import compare_main, main
from .loading import load_run, Run
from .report import analyze_bag, compare_bags, CompareReport, CSV_COLUMNS, RunReport
from .segments import J_M_DEFAULT, K_DEFAULT, Segment

__all__ = [
    'CSV_COLUMNS',
    'J_M_DEFAULT',
    'K_DEFAULT',
    'CompareReport',
    'Run',
    'RunReport',
    'Segment',
    'analyze_bag',
    'compare_bags',
    'compare_main',
    'load_run',
    'main',
]
