"""Loading a bag: the signals of a run aligned at the controller ticks by header stamp."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import math
from pathlib import Path
import sys
import time

import numpy as np

from mrfob_tools.bag import decode_messages, DecodeError, NoDataError, open_bag, read_raw, \
    stamp_ns

__all__ = ['Run', 'load_run', 'missing_ticks']

_CS = 'mrfob_interfaces/msg/ControllerState'
_GT = 'mrfob_interfaces/msg/SimGroundTruth'
_ENV = 'mrfob_interfaces/msg/EnvironmentState'
_PE = 'rcl_interfaces/msg/ParameterEvent'
_AS = 'mrfob_interfaces/msg/ActuatorState'
ENV_FIELDS = ('j_e', 'd_e', 'k_e')  # EnvironmentState fields that start a segment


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
    # What happened at each tick (ControllerState flags): no usable input, environment lost,
    # command clamped.
    stale_input: np.ndarray | None = None
    environment_lost: np.ndarray | None = None
    saturated: np.ndarray | None = None
    # The actuator's own flags, per actuator state (its stamps: t [s] on the ticks' time base).
    act_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    act_command_timeout: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    act_environment_lost: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def period(self) -> float:
        """Median controller tick period T [s]."""
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else float('nan')


def _find_topic(bag, msgtype: str, basename: str) -> str | None:
    cands = [t for t in bag.topics.values() if t.msgtype == msgtype]
    for t in cands:
        if t.name.rsplit('/', 1)[-1] == basename:
            return t.name
    return cands[0].name if cands else None


def _progress_printer(label: str, stream=None) -> Callable[[int, int, str], None]:
    """Return ``show(done, total, skipped)``: a progress line at most every 0.5 s on stderr.

    ``total`` counts the messages of the topics read; ``skipped`` says which are not.
    """
    stream = stream or sys.stderr
    last = [0.0]

    def show(done: int, total: int, skipped: str = '') -> None:
        now = time.monotonic()
        if done < total and now - last[0] < 0.5:
            return
        last[0] = now
        pct = 100.0 * done / total if total else 100.0
        print(f'analyze: reading {label}: {pct:5.1f} % ({done}/{total} messages{skipped})',
              file=stream, flush=True)

    return show


def _skipped(bag, wanted: list[str]) -> str:
    """Say which topics of ``bag`` are not read, and their messages ('' if none)."""
    rest = sorted(t for t in bag.topics if t not in wanted)
    if not rest:
        return ''
    count = sum(bag.topics[t].count for t in rest)
    return f'; not needed: {count} of {", ".join(rest)}'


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


def _read_sorted(bag, raw: dict, path: Path, topic: str,
                 msgtype: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Decode ``topic``; return its header stamps [ns] in order and its fields in that order.

    Out-of-order stamps are sorted stably (equal stamps keep the order of the bag).
    """
    msgs = _decode(raw[topic].data, msgtype, bag, topic, path)
    stamps = stamp_ns(msgs)
    if stamps.size > 1 and np.any(np.diff(stamps) < 0):
        order = np.argsort(stamps, kind='stable')
        stamps, msgs = stamps[order], {k: v[order] for k, v in msgs.items()}
    return stamps, msgs


def missing_ticks(tick: np.ndarray) -> int:
    """Return how many controller ticks a stamp-sorted ``tick`` counter sequence lacks [1].

    The controller numbers every tick it publishes, so a gap of the counter is a message that
    did not reach the bag (the recorder cannot count transport losses itself:
    :mod:`mrfob_tools.record_node`). A counter that steps back (a restarted controller)
    starts a new count.
    """
    step = np.diff(np.asarray(tick, dtype=np.int64))
    return int(np.sum(step[step > 1] - 1))


def _at_ticks(ticks: np.ndarray, stamps: np.ndarray, msgs: dict[str, np.ndarray],
              names: tuple[str, ...], tol: float) -> dict[str, np.ndarray]:
    """Fields ``names`` at each tick: the last sample at or before it, within ``tol`` [ns]."""
    return {k: _align(ticks, stamps, msgs[k], tol) for k in names}


def load_run(path: Path | str, *, recover: bool = False, label: str | None = None,
             progress: Callable[[int, int, str], None] | None = None) -> Run:
    """Read a bag and return its signals aligned at the controller ticks.

    ``progress(done, total, skipped)`` is called while reading (bags of 100,000 messages or
    more): messages read and to read of the topics the analysis needs; ``skipped`` names the
    others with their message count ('; not needed: N of /a, /b', or '').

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
    reading = None
    if progress is not None:
        skipped = _skipped(bag, wanted)

        def reading(done: int, total: int) -> None:
            progress(done, total, skipped)

    raw = read_raw(bag, wanted, progress=reading)
    if not raw[cs_topic].data:
        msg = f'{cs_topic} in {path} holds no messages'
        raise NoDataError(msg)
    ts, cs = _read_sorted(bag, raw, path, cs_topic, _CS)
    keep = np.concatenate(([True], np.diff(ts) > 0))  # a repeated stamp is not a new tick
    dropped = int(ts.size - np.count_nonzero(keep))
    if dropped:
        if dropped == ts.size - 1:
            msg = f'{cs_topic} in {path}: header stamps are constant (not set by the node?)'
            raise NoDataError(msg)
        notes.append(f'{dropped} controller_state messages with repeated stamps ignored')
        cs = {k: v[keep] for k, v in cs.items()}
        ts = ts[keep]
    n = ts.size
    missing = missing_ticks(cs['tick'])
    if missing:
        notes.append(f'{missing} controller ticks missing from {cs_topic} (tick counter gaps: '
                     f'lost in transport or by the recorder; {n} present)')
    period_ns = float(np.median(np.diff(ts))) if n > 1 else 1.0
    tol = 0.5 * period_ns
    nan = np.full(n, np.nan)

    has_truth = bool(gt_topic and raw[gt_topic].data)
    if has_truth:
        # Ground truth is stamped at the start of the plant period a tick acts in; in real
        # time the tick follows it by the loop latency, at 2 kHz often half a period or more
        # (loop latency in docs/benchmarks.md). 0.9 T and not T: in lockstep the
        # previous period's sample is exactly T before a tick and must not stand in for a
        # lost one (tests/tools/test_analyze_bag.py).
        gt = _at_ticks(ts, *_read_sorted(bag, raw, path, gt_topic, _GT), ('tau_frc', 'e_frc'),
                       0.9 * period_ns)
        tau_frc, e_frc = gt['tau_frc'], gt['e_frc']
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
        # environment parameters hold until the next sample: no tolerance
        env_at = _at_ticks(ts, *_read_sorted(bag, raw, path, env_topic, _ENV),
                           (*ENV_FIELDS, 'q'), math.inf)
    else:
        env_at = dict.fromkeys((*ENV_FIELDS, 'q'), nan)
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
    act_t = np.zeros(0)
    act_flags = {'command_timeout': np.zeros(0, dtype=bool),
                 'environment_lost': np.zeros(0, dtype=bool)}
    if as_topic and raw[as_topic].data:
        ta, act = _read_sorted(bag, raw, path, as_topic, _AS)
        theta = _at_ticks(ts, ta, act, ('theta',), tol)['theta']
        act_t = (ta - ts[0]) * 1e-9
        act_flags = {k: act[k].astype(bool) for k in act_flags}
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
        eps_frc=eps, has_truth=has_truth, has_env=has_env, params=params, notes=notes,
        stale_input=_flag(cs, 'stale_input', n), environment_lost=_flag(cs, 'environment_lost', n),
        saturated=_flag(cs, 'saturated', n), act_t=act_t,
        act_command_timeout=act_flags['command_timeout'],
        act_environment_lost=act_flags['environment_lost'])


def _flag(cs: dict, name: str, n: int) -> np.ndarray:
    """Return a boolean field of the controller states (all false if the bag lacks it)."""
    return cs[name].astype(bool) if name in cs else np.zeros(n, dtype=bool)
