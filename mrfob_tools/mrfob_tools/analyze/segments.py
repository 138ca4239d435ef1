"""Segments of a run (at environment, controller and parameter changes) and their metrics."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np

from mrfob_tools import metrics as m
from mrfob_tools.cli import format_number

from .loading import ENV_FIELDS, Run

__all__ = ['J_M_DEFAULT', 'K_DEFAULT', 'Segment', 'parameter_changes', 'segment_run']

J_M_DEFAULT = 0.14  # Table I actuator inertia J_m [kg m^2]
K_DEFAULT = 58.0  # Table I series stiffness k [N m/rad]
_CONTROLLER_FIELDS = ('mode', 'j_r', 'f_r', 'omega_q')
_SYMBOL = {'j_r': 'J_r', 'f_r': 'f_r', 'omega_q': 'omega_q', 'mode': 'mode', 'j_e': 'J_e',
           'd_e': 'd_e', 'k_e': 'k_e'}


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


def _changes(run: Run) -> list[tuple[float, str]]:
    """Change points (t [s], reason) of the environment, the controller and the parameters."""
    out = []
    for names, who in ((_CONTROLLER_FIELDS, 'controller'), (ENV_FIELDS, 'environment')):
        if who == 'environment' and not run.has_env:
            continue
        for name in names:
            x = getattr(run, name)
            if x.dtype.kind == 'f':
                # A value not known (NaN: no environment state yet, or none for a while) is no
                # change: each known value is compared with the previous known one (a real-time
                # bag read "J_e nan -> 0.001" at the first environment state).
                known = np.flatnonzero(~np.isnan(x))
                moved = x[known[1:]] != x[known[:-1]]
                pairs = zip(known[:-1][moved], known[1:][moved], strict=True)
            else:
                diff = np.flatnonzero(x[1:] != x[:-1]) + 1
                pairs = zip(diff - 1, diff, strict=True)
            for before, i in pairs:
                out.append((float(run.t[i]), f'{who}: {_SYMBOL[name]} {_change(x[before])} -> '
                                             f'{_change(x[i])}'))
    for t_ev, node, name, value in parameter_changes(run.params):
        if name != 'use_sim_time' and 0.0 < t_ev <= run.t[-1]:
            out.append((t_ev, f'{node.lstrip("/")}.{name} := {_change(value)}'))
    return sorted(out)


def parameter_changes(events) -> list[tuple[float, str, str, object]]:
    """Return the (t, node, name, value) of the /parameter_events that change a value.

    ``events`` are :attr:`Run.params` in bag order. An event that sets the value a parameter
    already has (declared with it, or set to it before: a request sent again) changes
    nothing and is left out, so one set is one change however often it was announced.
    """
    last: dict[tuple[str, str], object] = {}
    out = []
    for t_ev, node, name, value, changed in events:
        key = (node, name)
        if changed and not (key in last and last[key] == value):
            out.append((t_ev, node, name, value))
        last[key] = value
    return out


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


def _first_known(x: np.ndarray, i0: int, i1: int) -> float:
    """Return the first finite value of ``x[i0:i1]`` (NaN if none)."""
    known = np.flatnonzero(np.isfinite(x[i0:i1]))
    return float(x[i0 + known[0]]) if known.size else math.nan


def _params_at(run: Run, i: int, i1: int, t_i: float) -> dict:
    """Return the parameters in force in the segment of ticks [i, i1) starting at t_i [s].

    The environment's are its first state in the segment: one that starts before the first
    environment state arrives (a real-time recording) holds no other, since a change of them
    starts a segment.
    """
    p = {_SYMBOL[k]: (str(getattr(run, k)[i]) if k == 'mode' else float(getattr(run, k)[i]))
         for k in _CONTROLLER_FIELDS}
    if run.has_env:
        p.update({_SYMBOL[k]: _first_known(getattr(run, k), i, i1) for k in ENV_FIELDS})
    for t_ev, _node, name, value, _ in run.params:
        if t_ev <= t_i + 1e-12 and name in ('P', 'D', 'J_m', 'k') and \
                isinstance(value, (int, float)):
            p[name] = float(value)
    return p


def _environment_appears(run: Run, before: dict, params: dict, i0: int, i1: int) -> str:
    """Return a reason's part for an environment first known in this segment ('' if none).

    Its first state is no change point (nothing was known before it), so a segment that
    starts for another reason says where the environment values it shows come from.
    """
    if not all(math.isnan(before[_SYMBOL[k]]) and math.isfinite(params[_SYMBOL[k]])
               for k in ENV_FIELDS):
        return ''
    first = i0 + int(np.flatnonzero(np.isfinite(run.k_e[i0:i1]))[0])
    values = ', '.join(f'{_SYMBOL[k]} {_change(params[_SYMBOL[k]])}' for k in ENV_FIELDS)
    return f'; environment: first state at {run.t[first]:.3f} s: {values}'


def _step_like(r: np.ndarray) -> bool:
    return r.size > 1 and np.count_nonzero(np.diff(r)) < 0.01 * r.size


def _reduce_finite(values, how: Callable = np.mean) -> float | None:
    """``how`` over the finite values (mean by default); None when there are none."""
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return float(how(a)) if a.size else None


# Energies only where ground truth pairs with nearly every tick (in real time a late or stale
# tick, more than 0.9 T after its plant period began, has none): else the segment says how
# much there was.
_TRUTH_SHARE = 0.99


def _events(run: Run, i0: int, i1: int) -> dict:
    """Return what happened in ticks [i0, i1): counts of flagged ticks and states."""
    sl = slice(i0, i1)
    t0 = run.t[i0]
    t1 = run.t[i1] if i1 < run.t.size else math.inf
    in_seg = (run.act_t >= t0) & (run.act_t < t1)
    return {'ticks': int(i1 - i0),
            'stale_input_ticks': int(np.count_nonzero(run.stale_input[sl])),
            'environment_lost_ticks': int(np.count_nonzero(run.environment_lost[sl])),
            'saturated_ticks': int(np.count_nonzero(run.saturated[sl])),
            'actuator_states': int(np.count_nonzero(in_seg)),
            'command_timeout_states': int(np.count_nonzero(run.act_command_timeout[in_seg])),
            'environment_lost_states': int(np.count_nonzero(run.act_environment_lost[in_seg]))}


def _segment_metrics(run: Run, i0: int, i1: int, min_step: float, first_is_step: bool) -> dict:
    sl = slice(i0, i1)
    # The RMSE is over the ticks that ran on an input: a tick with stale input (no actuator
    # state to use) or a lost environment commanded 0 N m without looking; counted, not
    # averaged.
    err = run.tau_err[sl]
    valid = np.isfinite(err) & ~run.stale_input[sl] & ~run.environment_lost[sl]
    known = err[valid]
    out = {'rmse_tau_err': m.rmse(known),
           'max_abs_tau_err': float(np.max(np.abs(known))) if known.size else math.nan,
           'ticks_without_tau_err': int(err.size - np.count_nonzero(np.isfinite(err))),
           'ticks_excluded': int(err.size - known.size), 'step_like': False,
           **_events(run, i0, i1)}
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
        # The run's last tick starts no period: it has no ground truth by design.
        expected = e.size - (1 if i1 == run.t.size else 0)
        out['ground_truth_ticks'] = int(np.count_nonzero(ok))
        if expected and np.count_nonzero(ok) < _TRUTH_SHARE * expected:
            ok[:] = False  # too little to integrate an energy: no figure, the count says why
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


def segment_run(run: Run, merge: float, min_step: float, J_m: float, k: float,
                energy: bool) -> tuple[list[Segment], dict]:
    """Cut ``run`` at its change points; return the segments and the whole run's metrics.

    J_m [kg m^2] and k [N m/rad] are the plant of the passivity verdicts unless the bag's
    parameter events set them; ``energy=False`` drops the energy metrics.
    """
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
        params = _params_at(run, i0, i1, float(run.t[i0]))
        if s and run.has_env:
            reasons[s] += _environment_appears(run, segs[-1].params, params, i0, i1)
        t1 = float(run.t[i1]) if i1 < run.t.size else float(run.t[-1] + period)
        segs.append(Segment(s, i0, i1, float(run.t[i0]), t1, reasons[s], params,
                            _segment_metrics(run, i0, i1, min_step, first_is_step),
                            _passivity(params, period, J_m, k, cache)))
    # The whole run under the segments' rules: eps_frc counted from the run's first tick with
    # ground truth, energies only where ground truth pairs with nearly every tick.
    overall = _segment_metrics(run, 0, run.t.size, min_step, True)
    if not energy:
        for d in [overall, *(s.metrics for s in segs)]:
            for key in ('E_frc', 'E_MRFOB', 'min_eps_frc'):
                d.pop(key, None)
    return segs, overall
