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
  tick period), with J_m [kg m^2] and k [N m/rad] from ``--J-m``/``--k``
  (default Table I) unless the bag's /parameter_events carry them.

Segments start at environment changes (EnvironmentState j_e, d_e, k_e), at changes of the
controller parameters in force (ControllerState mode, j_r, f_r, omega_q) and at parameter
changes on /parameter_events (stamp of the event); change points closer than ``--merge``
seconds are one boundary (at the latest of them, when the change took effect).

Writes into DIR (default ``<BAG>_analysis``): ``metrics.json``, ``metrics.md``, ``signals.csv``
(aligned signals at the ticks) and ``fig5.png``, ``fig7.png`` (and ``fig4.png`` with ground
truth), in the style of the paper's figures (:mod:`mrfob_tools.figures`). ``compare`` analyses
each bag into DIR/<label>/ and writes ``comparison.md``/``.json`` (one table) and
``fig7_compare.png`` (one panel per run, Fig. 7) and ``fig5_compare.png``.

Exit status: 0; 1 for bad input (not a bag, empty, truncated, no mrfob topics, missing ground
truth with ``--energy``), with a one-line error on stderr; 2 for bad arguments.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
import math
from pathlib import Path
import sys
import time

import numpy as np

from mrfob_tools import metrics as m
from mrfob_tools.bag import BagError, decode_messages, DecodeError, NoDataError, open_bag, \
    read_raw, stamp_ns
from mrfob_tools.cli import CommandParser, format_number, report_error, to_json

__all__ = [
    'CompareReport',
    'Report',
    'Run',
    'Segment',
    'analyze_bag',
    'compare_bags',
    'compare_main',
    'load_run',
    'main',
]

J_M_DEFAULT = 0.14  # Table I actuator inertia J_m [kg m^2]
K_DEFAULT = 58.0  # Table I series stiffness k [N m/rad]
_CS = 'mrfob_interfaces/msg/ControllerState'
_GT = 'mrfob_interfaces/msg/SimGroundTruth'
_ENV = 'mrfob_interfaces/msg/EnvironmentState'
_PE = 'rcl_interfaces/msg/ParameterEvent'
_AS = 'mrfob_interfaces/msg/ActuatorState'
_CONTROLLER_FIELDS = ('mode', 'j_r', 'f_r', 'omega_q')
_ENV_FIELDS = ('j_e', 'd_e', 'k_e')
_SYMBOL = {'j_r': 'J_r', 'f_r': 'f_r', 'omega_q': 'omega_q', 'mode': 'mode', 'j_e': 'J_e',
           'd_e': 'd_e', 'k_e': 'k_e'}
CSV_COLUMNS = ('t', 'segment', 'tau_ref', 'tau_e', 'tau_err', 'u', 'tau_frc_hat', 'tau_m',
               'theta_dot', 'j_r', 'f_r', 'omega_q', 'j_e', 'd_e', 'k_e', 'q', 'tau_frc',
               'E_frc', 'E_MRFOB', 'eps_frc')


# ------------------------------------------------------------------------------------------
# data
# ------------------------------------------------------------------------------------------
@dataclass
class Run:
    """Signals of one bag at the controller ticks (duck-types OfflineResult for the figures).

    t [s] since the first tick (stamp t_start_ns [ns]); torques [N m]; theta_dot, q_dot [rad/s];
    q [rad]; j_r, j_e [kg m^2]; f_r, d_e [N m s/rad]; omega_q [rad/s]; k_e [N m/rad];
    E_frc, E_MRFOB, eps_frc [J] (NaN without ground truth); mode: str per tick.
    ``params`` holds /parameter_events as (t [s], node, name, value, changed) tuples.
    """

    label: str
    t: np.ndarray
    t_start_ns: int
    tau_ref: np.ndarray
    tau_e: np.ndarray
    tau_err: np.ndarray
    u: np.ndarray
    tau_frc_hat: np.ndarray
    tau_m: np.ndarray
    theta_dot: np.ndarray
    mode: np.ndarray
    j_r: np.ndarray
    f_r: np.ndarray
    omega_q: np.ndarray
    j_e: np.ndarray
    d_e: np.ndarray
    k_e: np.ndarray
    q: np.ndarray
    tau_frc: np.ndarray
    E_frc: np.ndarray
    E_MRFOB: np.ndarray
    eps_frc: np.ndarray
    has_truth: bool
    has_env: bool
    params: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    @property
    def period(self) -> float:
        """Median controller tick period T [s]."""
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else float('nan')


@dataclass
class Segment:
    """One segment [t0, t1) [s] of a run: why it starts, parameters in force, metrics."""

    index: int
    i0: int
    i1: int
    t0: float
    t1: float
    reason: str
    params: dict
    metrics: dict
    passivity: dict | None = None

    def to_dict(self) -> dict:
        """Return a JSON-ready dict."""
        return {'index': self.index, 't0': self.t0, 't1': self.t1, 'ticks': self.i1 - self.i0,
                'reason': self.reason, 'params': self.params, 'metrics': self.metrics,
                'passivity': self.passivity}


@dataclass
class Report:
    """Result of :func:`analyze_bag`: segments, whole-run metrics, notes and written files."""

    bag: Path
    label: str
    run: Run
    segments: list[Segment]
    overall: dict
    notes: list[str]
    files: dict[str, Path] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Return a JSON-ready dict (without the signals)."""
        return {'bag': str(self.bag), 'label': self.label, 'notes': self.notes,
                'ticks': int(self.run.t.size), 'period': self.run.period,
                'duration': float(self.run.t[-1] - self.run.t[0]) if self.run.t.size else 0.0,
                'has_ground_truth': self.run.has_truth, 'overall': self.overall,
                'segments': [s.to_dict() for s in self.segments],
                'parameter_events': [
                    {'t': t, 'node': node, 'name': name, 'value': value, 'changed': changed}
                    for t, node, name, value, changed in self.run.params]}

    def markdown(self) -> str:
        """Return the metrics as Markdown (one table row per segment plus the whole run)."""
        return _markdown(self)


@dataclass
class CompareReport:
    """Result of :func:`compare_bags`: one :class:`Report` per bag and the comparison table."""

    reports: list[Report]
    rows: list[dict]
    files: dict[str, Path] = field(default_factory=dict)

    def markdown(self) -> str:
        """Return the comparison table as Markdown."""
        return _compare_markdown(self)


# ------------------------------------------------------------------------------------------
# loading
# ------------------------------------------------------------------------------------------
def _find_topic(bag, msgtype: str, basename: str) -> str | None:
    cands = [t for t in bag.topics.values() if t.msgtype == msgtype]
    for t in cands:
        if t.name.rsplit('/', 1)[-1] == basename:
            return t.name
    return cands[0].name if cands else None


def _progress_printer(label: str, stream=None) -> Callable[[int, int], None]:
    stream = stream or sys.stderr
    last = [0.0]

    def show(done: int, total: int) -> None:
        now = time.monotonic()
        if done < total and now - last[0] < 0.5:
            return
        last[0] = now
        pct = 100.0 * done / total if total else 100.0
        print(f'analyze: reading {label}: {pct:5.1f} % ({done}/{total} messages)',
              file=stream, flush=True)

    return show


def _param_value(v):
    kinds = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
             5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
             8: 'double_array_value', 9: 'string_array_value'}
    name = kinds.get(int(v.type))
    if name is None:
        return None
    value = getattr(v, name)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return list(value) if isinstance(value, (list, tuple)) else value


def _align(t_ref: np.ndarray, t_src: np.ndarray, values: np.ndarray, tol: float) -> np.ndarray:
    """Value of the last source sample at or before each t_ref within ``tol`` [ns] (else NaN)."""
    idx = np.searchsorted(t_src, t_ref, side='right') - 1
    ok = idx >= 0
    out = np.full(t_ref.shape, np.nan)
    j = idx[ok]
    good = (t_ref[ok] - t_src[j]) <= tol
    sel = np.flatnonzero(ok)[good]
    out[sel] = values[j[good]]
    return out


def _mrfob_energy(hat: np.ndarray, theta: np.ndarray, theta_dot: np.ndarray,
                  dt: np.ndarray) -> np.ndarray:
    """E_MR-FOB at each tick [J] (eq. 20): sum over earlier periods of tau_frc_hat dtheta.

    tau_frc_hat is held over a period, so its energy is exactly tau_frc_hat[k] (theta[k+1] -
    theta[k]); a period without both thetas uses theta_dot[k] dt[k] (dt: the n - 1 tick
    intervals [s]).
    """
    step = np.diff(theta)
    missing = np.isnan(step)
    step[missing] = theta_dot[:-1][missing] * dt[missing]
    return np.concatenate(([0.0], np.cumsum(hat[:-1] * step)))


def _decode(data: list, msgtype: str, bag, topic: str, path: Path) -> dict:
    """decode_messages, with the topic and the bag named in the error (damaged payloads)."""
    try:
        return decode_messages(data, msgtype, bag.typestore)
    except DecodeError as exc:
        msg = f'{topic} in {path}: {exc}'
        raise DecodeError(msg) from None


def load_run(path: Path | str, *, recover: bool = False, label: str | None = None,
             progress: Callable[[int, int], None] | None = None) -> Run:
    """Read a bag and return its signals aligned at the controller ticks.

    Raises
    ------
    BagReadError : not a readable bag. NoDataError : no mrfob topics / no controller_state.
    """
    path = Path(path)
    bag = open_bag(path, recover=recover)
    notes = list(bag.notes)
    cs_topic = _find_topic(bag, _CS, 'controller_state')
    if cs_topic is None:
        mrfob = sorted(t.name for t in bag.topics.values()
                       if t.msgtype.startswith('mrfob_interfaces/'))
        if not mrfob:
            names = ', '.join(sorted(bag.topics)) or 'none'
            msg = f'no mrfob topics in {path} (topics: {names})'
        else:
            msg = f'no controller_state topic in {path} (mrfob topics: {", ".join(mrfob)})'
        raise NoDataError(msg)
    gt_topic = _find_topic(bag, _GT, 'sim_ground_truth')
    env_topic = _find_topic(bag, _ENV, 'environment_state')
    pe_topic = '/parameter_events' if bag.topics.get('/parameter_events', None) and \
        bag.topics['/parameter_events'].msgtype == _PE else None
    as_topic = _find_topic(bag, _AS, 'actuator_state')
    wanted = [t for t in (cs_topic, gt_topic, env_topic, pe_topic, as_topic) if t]
    raw = read_raw(bag, wanted, progress=progress)
    if not raw[cs_topic].data:
        msg = f'{cs_topic} in {path} holds no messages'
        raise NoDataError(msg)
    cs = _decode(raw[cs_topic].data, _CS, bag, cs_topic, path)
    ts = stamp_ns(cs)
    if ts.size > 1 and not np.all(np.diff(ts) > 0):
        order = np.argsort(ts, kind='stable')
        keep = np.concatenate(([True], np.diff(ts[order]) > 0))
        dropped = int(ts.size - np.count_nonzero(keep))
        if dropped == ts.size - 1:
            msg = f'{cs_topic} in {path}: header stamps are constant (not set by the node?)'
            raise NoDataError(msg)
        if dropped:
            notes.append(f'{dropped} controller_state messages with repeated stamps ignored')
        sel = order[keep]
        cs = {k: v[sel] for k, v in cs.items()}
        ts = ts[sel]
    n = ts.size
    period_ns = float(np.median(np.diff(ts))) if n > 1 else 1.0
    tol = 0.5 * period_ns
    nan = np.full(n, np.nan)

    has_truth = bool(gt_topic and raw[gt_topic].data)
    if has_truth:
        gt = _decode(raw[gt_topic].data, _GT, bag, gt_topic, path)
        tg = stamp_ns(gt)
        order = np.argsort(tg, kind='stable')
        tg = tg[order]
        tau_frc = _align(ts, tg, gt['tau_frc'][order], tol)
        e_frc = _align(ts, tg, gt['e_frc'][order], tol)
        # The last tick starts no period, so it has no ground truth by design: not a gap.
        missing = int(np.count_nonzero(np.isnan(e_frc[:-1])))
        if missing:
            notes.append(f'ground truth missing at {missing} of {n} ticks (energy metrics '
                         'use the ticks where it is present)')
    else:
        tau_frc = e_frc = nan
        notes.append('no sim_ground_truth in the bag: energy metrics (E_frc, E_MR-FOB, '
                     'min eps_frc) omitted')

    has_env = bool(env_topic and raw[env_topic].data)
    if has_env:
        env = _decode(raw[env_topic].data, _ENV, bag, env_topic, path)
        te = stamp_ns(env)
        order = np.argsort(te, kind='stable')
        te = te[order]
        # environment parameters hold until the next sample: no tolerance
        env_at = {k: _align(ts, te, env[k][order], math.inf) for k in (*_ENV_FIELDS, 'q')}
    else:
        env_at = dict.fromkeys((*_ENV_FIELDS, 'q'), nan)
        notes.append('no environment_state in the bag: no segmentation at environment changes')

    params = []
    if pe_topic:
        t0 = int(ts[0])
        for log_time, data in zip(raw[pe_topic].log_time, raw[pe_topic].data, strict=True):
            ev = bag.deserialize(data, _PE)
            stamp = int(ev.stamp.sec) * 1_000_000_000 + int(ev.stamp.nanosec)
            t_ev = ((stamp or int(log_time)) - t0) * 1e-9
            for plist, changed in ((ev.new_parameters, False), (ev.changed_parameters, True)):
                for p in plist:
                    params.append((t_ev, ev.node, p.name, _param_value(p.value), changed))

    theta_dot = cs['theta_dot']
    hat = cs['tau_frc_hat']
    t = (ts - ts[0]) * 1e-9
    if as_topic and raw[as_topic].data:
        act = _decode(raw[as_topic].data, _AS, bag, as_topic, path)
        ta = stamp_ns(act)
        order = np.argsort(ta, kind='stable')
        theta = _align(ts, ta[order], act['theta'][order], tol)
    else:
        theta = nan
        notes.append('no actuator_state in the bag: E_MR-FOB from theta_dot at the ticks '
                     '(rectangle rule) instead of the displacement of theta')
    E_MRFOB = _mrfob_energy(hat, theta, theta_dot, np.diff(t))
    unknown = int(np.count_nonzero(~np.isfinite(cs['tau_err'])))
    if unknown:
        notes.append(f'{unknown} of {n} ticks have no tau_err (stale input: no actuator state '
                     'to use); RMSE and max |tau_err| are over the other ticks')
    eps = e_frc - E_MRFOB if has_truth else nan
    return Run(
        label=label or path.name.removesuffix('.mcap'), t=t, t_start_ns=int(ts[0]),
        tau_ref=cs['tau_ref'], tau_e=cs['tau_e'], tau_err=cs['tau_err'], u=cs['u'],
        tau_frc_hat=hat, tau_m=cs['tau_m'], theta_dot=theta_dot, mode=cs['mode'],
        j_r=cs['j_r'], f_r=cs['f_r'], omega_q=cs['omega_q'], j_e=env_at['j_e'],
        d_e=env_at['d_e'], k_e=env_at['k_e'], q=env_at['q'], tau_frc=tau_frc,
        E_frc=e_frc if has_truth else nan,
        E_MRFOB=E_MRFOB,
        eps_frc=eps, has_truth=has_truth, has_env=has_env, params=params, notes=notes)


# ------------------------------------------------------------------------------------------
# segmentation and metrics
# ------------------------------------------------------------------------------------------
def _changes(run: Run) -> list[tuple[float, str]]:
    """Change points (t [s], reason) of the environment, the controller and the parameters."""
    out = []
    for names, who in ((_CONTROLLER_FIELDS, 'controller'), (_ENV_FIELDS, 'environment')):
        if who == 'environment' and not run.has_env:
            continue
        for name in names:
            x = getattr(run, name)
            if x.dtype.kind == 'f':
                diff = np.flatnonzero(~((x[1:] == x[:-1]) | (np.isnan(x[1:])
                                                              & np.isnan(x[:-1])))) + 1
            else:
                diff = np.flatnonzero(x[1:] != x[:-1]) + 1
            for i in diff:
                out.append((float(run.t[i]),
                            f'{who}: {_SYMBOL[name]} {_change(x[i - 1])} -> {_change(x[i])}'))
    for t_ev, node, name, value, changed in run.params:
        if changed and name != 'use_sim_time' and 0.0 < t_ev <= run.t[-1]:
            out.append((t_ev, f'{node.lstrip("/")}.{name} := {_change(value)}'))
    return sorted(out)


def _change(v) -> str:
    """Return a value as a change-point reason writes it: 6 digits, NaN as 'nan', text as is."""
    return format_number(v, '.6g', missing=None)


def _boundaries(run: Run, merge: float) -> list[tuple[float, list[str]]]:
    groups: list[list] = []
    for t_c, reason in _changes(run):
        if groups and t_c - groups[-1][0] <= merge:
            groups[-1][1] = t_c
            groups[-1][2].append(reason)
        else:
            groups.append([t_c, t_c, [reason]])
    return [(t_last, reasons) for _, t_last, reasons in groups]


def _params_at(run: Run, i: int, t_i: float) -> dict:
    p = {_SYMBOL[k]: (str(getattr(run, k)[i]) if k == 'mode' else float(getattr(run, k)[i]))
         for k in _CONTROLLER_FIELDS}
    if run.has_env:
        p.update({_SYMBOL[k]: float(getattr(run, k)[i]) for k in _ENV_FIELDS})
    for t_ev, _node, name, value, _ in run.params:
        if t_ev <= t_i + 1e-12 and name in ('P', 'D', 'J_m', 'k') and \
                isinstance(value, (int, float)):
            p[name] = float(value)
    return p


def _step_like(r: np.ndarray) -> bool:
    return r.size > 1 and np.count_nonzero(np.diff(r)) < 0.01 * r.size


def _reduce_finite(values, how: Callable = np.mean) -> float | None:
    """``how`` over the finite values (mean by default); None when there are none."""
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return float(how(a)) if a.size else None


def _segment_metrics(run: Run, i0: int, i1: int, min_step: float, first_is_step: bool) -> dict:
    sl = slice(i0, i1)
    # Ticks without an actuator state (stale input) have no tau_err: counted, not averaged.
    err = run.tau_err[sl]
    known = err[np.isfinite(err)]
    out = {'rmse_tau_err': m.rmse(known),
           'max_abs_tau_err': float(np.max(np.abs(known))) if known.size else math.nan,
           'ticks_without_tau_err': int(err.size - known.size), 'step_like': False}
    r = run.tau_ref[sl]
    if _step_like(r):
        j = 0
        if not first_is_step:  # a segment cut mid-step: start at the first step inside it
            ch = np.flatnonzero(np.diff(r) != 0.0)
            j = int(ch[0]) + 1 if ch.size else r.size
        t, rr, y = run.t[sl][j:], r[j:], run.tau_e[sl][j:]
        if rr.size > 1:
            sse = m.steady_state_error(t, rr, y, min_duration=min_step)
            ov = m.overshoot(t, rr, y, min_duration=min_step)
            st = m.settling_time(t, rr, y, min_duration=min_step)
            st = np.where(np.isnan(ov), -1.0, st)  # zero-size steps (NaN overshoot): no settling
            st = st[st >= 0.0] if st.size else st
            out.update({
                'step_like': True, 'steps': int(sse.size),
                'steady_state_error': _reduce_finite(np.abs(sse)),
                'overshoot_pct': _reduce_finite(ov),
                'overshoot_max_pct': _reduce_finite(ov, np.max),
                'settling_time': _reduce_finite(st),
                'unsettled_steps': int(np.count_nonzero(np.isnan(st)))})
    if run.has_truth:
        e = run.E_frc[sl]
        ok = np.isfinite(e)
        if np.any(ok):
            e_ok = e[ok]
            em = run.E_MRFOB[sl][ok]
            eps = run.eps_frc[sl][ok]
            out.update({'E_frc': float(e_ok[-1] - e_ok[0]), 'E_MRFOB': float(em[-1] - em[0]),
                        'min_eps_frc': m.min_eps(eps - eps[0])})
    return out


def _passivity(params: dict, period: float, J_m: float, k: float, cache: dict) -> dict | None:
    if params.get('mode') != 'mrfob':
        return None
    J_m = params.get('J_m', J_m)
    k = params.get('k', k)
    key = (J_m, k, params['J_r'], params['f_r'], params['omega_q'], period,
           params.get('P'), params.get('D'))
    if key in cache:
        return cache[key]
    try:
        from mrfob_control.core import passivity as pas

        guard = pas.guard
    except (ImportError, AttributeError) as exc:
        cache[key] = {'available': False, 'reason': f'passivity check unavailable: {exc}'}
        return cache[key]
    pd = None
    if params.get('P') is not None and params.get('D') is not None:
        pd = pas.PDClosed(P=params['P'], D=params['D'])
    sampled = bool(period and math.isfinite(period))
    result = {'available': True, 'J_m': J_m, 'k': k}
    try:
        verdict = guard(J_m, k, params['J_r'], params['f_r'], params['omega_q'],
                        sample_period=period if sampled else None, pd=pd)
    except ValueError as exc:
        result['continuous'] = {'passive': None, 'reason': f'invalid parameters: {exc}'}
        result['sampled'] = dict(result['continuous'])
    else:
        result['continuous'] = {'passive': bool(verdict.continuous.passive),
                                'reason': verdict.continuous.reason}
        # A run of one tick has no period to sample at: its sampled column repeats the
        # continuous verdict.
        rep = verdict.sampled or verdict.continuous
        result['sampled'] = {'passive': bool(rep.passive), 'reason': rep.reason}
    cache[key] = result
    return result


def _segments(run: Run, merge: float, min_step: float, J_m: float, k: float,
              energy: bool) -> tuple[list[Segment], dict]:
    cuts = _boundaries(run, merge)
    idx = [0]
    reasons = ['start of run']
    for t_b, why in cuts:
        i = int(np.searchsorted(run.t, t_b - 1e-12, side='left'))
        if i <= idx[-1]:
            reasons[-1] = '; '.join([reasons[-1], *why]) if idx[-1] else reasons[-1]
            continue
        if i >= run.t.size:
            continue
        idx.append(i)
        reasons.append('; '.join(why))
    idx.append(run.t.size)
    cache: dict = {}
    period = run.period
    segs = []
    for s, (i0, i1) in enumerate(zip(idx[:-1], idx[1:], strict=True)):
        first_is_step = i0 == 0 or run.tau_ref[i0] != run.tau_ref[i0 - 1]
        params = _params_at(run, i0, float(run.t[i0]))
        t1 = float(run.t[i1]) if i1 < run.t.size else float(run.t[-1] + period)
        segs.append(Segment(s, i0, i1, float(run.t[i0]), t1, reasons[s], params,
                            _segment_metrics(run, i0, i1, min_step, first_is_step),
                            _passivity(params, period, J_m, k, cache)))
    overall = _segment_metrics(run, 0, run.t.size, min_step, True)
    if run.has_truth:
        eps = run.eps_frc[np.isfinite(run.eps_frc)]
        overall['min_eps_frc'] = m.min_eps(eps)
    if not energy:
        for d in [overall, *(s.metrics for s in segs)]:
            for key in ('E_frc', 'E_MRFOB', 'min_eps_frc'):
                d.pop(key, None)
    return segs, overall


# ------------------------------------------------------------------------------------------
# outputs
# ------------------------------------------------------------------------------------------
_YES_NO = {True: 'yes', False: 'no', None: '-'}  # a passivity verdict; None: not decided


def _verdict(p: dict | None) -> str:
    if p is None:
        return 'n/a'
    if not p.get('available', True):
        return 'unavailable'
    return f"{_YES_NO[p['continuous']['passive']]} / {_YES_NO[p['sampled']['passive']]}"


_MD_COLUMNS = ('segment', 't0 [s]', 't1 [s]', 'mode', 'J_r', 'f_r', 'omega_q', 'J_e', 'd_e',
               'k_e', 'RMSE tau_err [N m]', 'SSE [N m]', 'overshoot [%]', 'settling [s]',
               'E_frc [J]', 'E_MR-FOB [J]', 'min eps [J]', 'passive (cont./sampled)')


def _row(name: str, t0, t1, params: dict, met: dict, passivity) -> list[str]:
    cell = format_number
    return [name, cell(t0, '.3f'), cell(t1, '.3f'), params.get('mode', '-'),
            *(cell(params.get(k)) for k in ('J_r', 'f_r', 'omega_q', 'J_e', 'd_e', 'k_e')),
            cell(met.get('rmse_tau_err')), cell(met.get('steady_state_error')),
            cell(met.get('overshoot_pct')), cell(met.get('settling_time')),
            cell(met.get('E_frc')), cell(met.get('E_MRFOB')), cell(met.get('min_eps_frc')),
            passivity]


def _table(header: Sequence[str], rows: list[list[str]]) -> str:
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return '\n'.join(lines)


def _markdown(rep: Report) -> str:
    rows = [_row(str(s.index), s.t0, s.t1, s.params, s.metrics, _verdict(s.passivity))
            for s in rep.segments]
    run = rep.run
    rows.append(_row('all', float(run.t[0]), float(run.t[-1] + run.period),
                     rep.segments[0].params if len(rep.segments) == 1 else {}, rep.overall,
                     ''))
    text = [f'# Analysis of {rep.bag}', '',
            f'{run.t.size} controller ticks, T = {run.period * 1e3:.4g} ms, '
            f'{float(run.t[-1]):.3f} s; units: J_r, J_e kg m^2; f_r, d_e N m s/rad; '
            'omega_q rad/s; k_e N m/rad.', '', _table(_MD_COLUMNS, rows), '',
            '## Segments', '']
    text += [f'- {s.index}: {s.reason}' for s in rep.segments]
    if rep.notes:
        text += ['', '## Notes', ''] + [f'- {n}' for n in rep.notes]
    return '\n'.join(text) + '\n'


def _write_csv(run: Run, segs: list[Segment], path: Path) -> Path:
    seg = np.zeros(run.t.size)
    for s in segs:
        seg[s.i0:s.i1] = s.index
    cols = [run.t, seg] + [getattr(run, c) for c in CSV_COLUMNS[2:]]
    data = np.column_stack(cols)
    np.savetxt(path, data, delimiter=',', header=','.join(CSV_COLUMNS), comments='',
               fmt=['%.9f', '%d'] + ['%.10g'] * (len(CSV_COLUMNS) - 2))
    return path


def _figures(rep: Report, out: Path) -> dict[str, Path]:
    from mrfob_tools import figures

    run = rep.run
    switches = [s.t0 for s in rep.segments[1:]]
    labels = [f'seg {s.index}' for s in rep.segments]
    files = {'fig5': figures.plot_fig5([run], out / 'fig5.png', title=rep.label),
             'fig7': figures.plot_fig7([run], out / 'fig7.png', switch_times=switches,
                                       env_labels=labels, title=rep.label)}
    if run.has_truth:
        files['fig4'] = figures.plot_fig4(run, out / 'fig4.png', title=rep.label)
    return files


def analyze_bag(path: Path | str, out_dir: Path | str | None = None, *, recover: bool = False,
                energy: bool | None = None, J_m: float = J_M_DEFAULT, k: float = K_DEFAULT,
                merge: float = 0.02, min_step: float = 0.05, label: str | None = None,
                figures: bool = True, progress: bool = True) -> Report:
    """Analyse one bag; write metrics.json/.md, signals.csv and figures into ``out_dir``.

    Parameters
    ----------
    path : bag directory (or .mcap file). out_dir : output folder; None writes nothing.
    recover : read the storage sequentially even with metadata.yaml (truncated bag).
    energy : True requires ground truth (NoDataError without it); False omits the energy
        metrics; None (default) reports them when the bag has ground truth.
    J_m : actuator inertia [kg m^2] and k : series stiffness [N m/rad] for the passivity
        verdict, unless /parameter_events carry J_m and k.
    merge : change points closer than this [s] form one segment boundary.
    min_step : shortest reference step counted by the step metrics [s].
    label : run name (default: the bag's directory name). progress : print progress on
        stderr while reading.
    """
    path = Path(path)
    show = _progress_printer(str(path)) if progress else None
    run = load_run(path, recover=recover, label=label, progress=show)
    if energy and not run.has_truth:
        msg = f'no sim_ground_truth in {path}: energy metrics were requested'
        raise NoDataError(msg)
    segs, overall = _segments(run, merge, min_step, J_m, k, energy is not False)
    notes = list(run.notes)
    if any(s.passivity and not s.passivity.get('available', True) for s in segs):
        notes.append(next(s.passivity['reason'] for s in segs
                          if s.passivity and not s.passivity.get('available', True)))
    elif any(s.passivity for s in segs) and not any(
            'J_m' in s.params or 'k' in s.params for s in segs):
        notes.append(f'passivity verdicts use J_m = {J_m} kg m^2, k = {k} N m/rad (not in '
                     'the bag)')
    rep = Report(path, run.label, run, segs, overall, notes)
    if out_dir is not None:
        _write_outputs(rep, Path(out_dir), figures)
    return rep


def _write_outputs(rep: Report, out: Path, figures: bool) -> None:
    """Write the outputs into a temporary sibling folder, then move them into ``out``.

    Issue 7: nothing is written half-way; a failure while writing (disk full, a figure error)
    leaves ``out`` as it was and removes the temporary folder.
    """
    import shutil
    import tempfile

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', suffix='.partial', dir=out.parent))
    try:
        files = {'metrics.json': tmp / 'metrics.json', 'metrics.md': tmp / 'metrics.md'}
        files['metrics.json'].write_text(to_json(rep.to_dict()) + '\n')
        files['metrics.md'].write_text(rep.markdown())
        files['signals.csv'] = _write_csv(rep.run, rep.segments, tmp / 'signals.csv')
        if figures:
            files.update(_figures(rep, tmp))
        out.mkdir(exist_ok=True)
        for key, f in files.items():
            rep.files[key] = f.replace(out / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# ------------------------------------------------------------------------------------------
# compare
# ------------------------------------------------------------------------------------------
_CMP_COLUMNS = ('run', *_MD_COLUMNS)


def _compare_markdown(cmp: CompareReport) -> str:
    rows = [[r['run'], *r['cells']] for r in cmp.rows]
    text = ['# Comparison', '', _table(_CMP_COLUMNS, rows), '']
    for rep in cmp.reports:
        if rep.notes:
            text += [f'- {rep.label}: {n}' for n in rep.notes]
    return '\n'.join(text) + '\n'


def compare_bags(paths: Sequence[Path | str], out_dir: Path | str | None = None, *,
                 labels: Sequence[str] | None = None, **kwargs) -> CompareReport:
    """Analyse several bags and put them side by side (Fig. 7 panels plus one table).

    ``kwargs`` go to :func:`analyze_bag`; each bag's own outputs go to ``out_dir/<label>/``.
    """
    if not paths:
        msg = 'compare needs at least one bag'
        raise NoDataError(msg)
    labels = list(labels) if labels else []
    names = labels + [Path(p).name for p in paths[len(labels):]]
    seen: dict[str, int] = {}
    for i, name in enumerate(names):  # unique folder names
        if name in seen:
            seen[name] += 1
            names[i] = f'{name}_{seen[name]}'
        else:
            seen[name] = 0
    out = None if out_dir is None else Path(out_dir)
    reports = [analyze_bag(p, None if out is None else out / name, label=name, **kwargs)
               for p, name in zip(paths, names, strict=True)]
    rows = []
    for rep in reports:
        for s in rep.segments:
            rows.append({'run': rep.label, 'segment': s.index,
                         'cells': _row(str(s.index), s.t0, s.t1, s.params, s.metrics,
                                       _verdict(s.passivity)),
                         'params': s.params, 'metrics': s.metrics, 'passivity': s.passivity})
        rows.append({'run': rep.label, 'segment': 'all',
                     'cells': _row('all', float(rep.run.t[0]),
                                   float(rep.run.t[-1] + rep.run.period), {}, rep.overall, ''),
                     'params': {}, 'metrics': rep.overall, 'passivity': None})
    cmp = CompareReport(reports, rows)
    if out is not None:
        from mrfob_tools import figures

        out.mkdir(parents=True, exist_ok=True)
        cmp.files['comparison.md'] = out / 'comparison.md'
        cmp.files['comparison.md'].write_text(cmp.markdown())
        cmp.files['comparison.json'] = out / 'comparison.json'
        cmp.files['comparison.json'].write_text(to_json(
            [{k: v for k, v in r.items() if k != 'cells'} for r in rows]) + '\n')
        if kwargs.get('figures', True):
            first = reports[0]
            env_cuts = [s for s in first.segments[1:] if 'environment' in s.reason]
            env_labels = []
            for s in [first.segments[0], *env_cuts]:
                env_labels.append(f'k_e = {format_number(s.params.get("k_e"))}'
                                  if 'k_e' in s.params
                                  else '')
            cmp.files['fig7_compare'] = figures.plot_fig7(
                [r.run for r in reports], out / 'fig7_compare.png',
                switch_times=[s.t0 for s in env_cuts], env_labels=env_labels)
            cmp.files['fig5_compare'] = figures.plot_fig5(
                [r.run for r in reports], out / 'fig5_compare.png')
    return cmp


# ------------------------------------------------------------------------------------------
# command line
# ------------------------------------------------------------------------------------------
def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument('--out', default=None, metavar='DIR', help='output folder')
    p.add_argument('--recover', action='store_true',
                   help='read the storage files sequentially (truncated bag); automatic '
                        'when metadata.yaml is missing')
    g = p.add_mutually_exclusive_group()
    g.add_argument('--energy', dest='energy', action='store_true', default=None,
                   help='require simulation ground truth (error without it)')
    g.add_argument('--no-energy', dest='energy', action='store_false',
                   help='omit the energy metrics')
    p.add_argument('--J-m', dest='J_m', type=float, default=J_M_DEFAULT,
                   help=f'actuator inertia J_m for the passivity verdict [kg m^2] '
                        f'(default {J_M_DEFAULT}, Table I)')
    p.add_argument('--k', type=float, default=K_DEFAULT,
                   help=f'series stiffness k for the passivity verdict [N m/rad] '
                        f'(default {K_DEFAULT}, Table I)')
    p.add_argument('--merge', type=float, default=0.02,
                   help='change points closer than this form one boundary [s] (default 0.02)')
    p.add_argument('--min-step', type=float, default=0.05,
                   help='shortest reference step for the step metrics [s] (default 0.05)')
    p.add_argument('--no-figures', dest='figures', action='store_false',
                   help='skip the PNG figures')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')


def _kwargs(opts) -> dict:
    return {'recover': opts.recover, 'energy': opts.energy, 'J_m': opts.J_m, 'k': opts.k,
            'merge': opts.merge, 'min_step': opts.min_step, 'figures': opts.figures,
            'progress': not opts.quiet}


def _default_out(bag: str, suffix: str) -> Path:
    p = Path(bag.rstrip('/'))
    return p.with_name(p.name.removesuffix('.mcap') + suffix)


def main(argv: Sequence[str] | None = None) -> int:
    """``analyze BAG [--out DIR]``: print the metrics table and the output folder."""
    p = CommandParser(prog='analyze', description='Metrics and figures of one recorded mrfob run.')
    p.add_argument('bag', metavar='BAG', help='bag directory (or .mcap file)')
    _common(p)
    opts = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    out = Path(opts.out) if opts.out else _default_out(opts.bag, '_analysis')
    try:
        rep = analyze_bag(opts.bag, out, **_kwargs(opts))
    except BagError as exc:
        return report_error('analyze', exc, 1)
    except OSError as exc:  # e.g. --out is a file or not writable: one line, no traceback
        return report_error('analyze', f'cannot write {out}: {exc.strerror or exc}', 1)
    print(rep.markdown())
    print(f'written to {out}')
    return 0


def compare_main(argv: Sequence[str] | None = None) -> int:
    """``compare BAG... [--out DIR]``: print the comparison table and the output folder."""
    p = CommandParser(prog='compare', description='Several recorded mrfob runs side by side.')
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag directories (or .mcap files)')
    p.add_argument('--labels', nargs='+', default=None, help='run names (default: bag names)')
    _common(p)
    opts = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    out = Path(opts.out) if opts.out else _default_out(opts.bags[0], '_compare')
    if opts.labels and len(opts.labels) > len(opts.bags):
        p.error(f'{len(opts.labels)} labels for {len(opts.bags)} bags')
    try:
        cmp = compare_bags(opts.bags, out, labels=opts.labels, **_kwargs(opts))
    except BagError as exc:
        return report_error('compare', exc, 1)
    except OSError as exc:  # e.g. --out is a file or not writable: one line, no traceback
        return report_error('compare', f'cannot write {out}: {exc.strerror or exc}', 1)
    print(cmp.markdown())
    print(f'written to {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
