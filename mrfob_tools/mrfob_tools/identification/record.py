"""The measured actuator signals of a bag: theta, theta', tau_m (applied), tau_e.

Only ``ActuatorState`` is read (what a real actuator reports); simulation ground truth in the
bag is never looked at. A lockstep actuator re-sends a state while it waits, so repeated
stamps are dropped (the first one kept); samples are sorted by stamp.

Timing of tau_m: ``ActuatorState.tau_m`` at stamp t_k is the torque applied over the period
that *ended* at t_k, [t_(k-1), t_k) (zero-order hold). The torque acting around the instant
t_k, where theta, tau_e are sampled, is therefore taken as the mean of the periods on either
side, (tau_m[k] + tau_m[k+1]) / 2 (:attr:`ActuatorRecord.tau_m_at_samples`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrfob_tools.bag import BagError, decode_messages, open_bag, read_raw, stamp_ns
from mrfob_tools.identification.errors import IdentificationError

__all__ = ['ActuatorRecord', 'load_record']

_AS = 'mrfob_interfaces/msg/ActuatorState'


@dataclass(frozen=True)
class ActuatorRecord:
    """Actuator samples of one bag, one entry per control period (uniform, sorted)."""

    source: str  # where it came from (bag path)
    t: np.ndarray  # time since the first sample [s]
    theta: np.ndarray  # motor angle theta [rad]
    theta_dot: np.ndarray  # motor velocity theta' [rad/s]
    tau_m: np.ndarray  # torque applied over the period ending at each sample [N m]
    tau_e: np.ndarray  # spring torque tau_e [N m]
    excluded: np.ndarray  # bool: saturated, command timeout or environment lost
    saturated: np.ndarray  # bool: the period's command was clamped to tau_max

    @property
    def period(self) -> float:
        """Sample period T [s] (median of the stamp differences)."""
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else float('nan')

    @property
    def duration(self) -> float:
        """Recorded time [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size > 1 else 0.0

    @property
    def tau_m_at_samples(self) -> np.ndarray:
        """tau_m around each sample instant [N m]: mean of the periods before and after it."""
        after = np.append(self.tau_m[1:], self.tau_m[-1])
        return 0.5 * (self.tau_m + after)


def load_record(path: Path | str) -> ActuatorRecord:
    """Read ``actuator_state`` of a bag into an :class:`ActuatorRecord`.

    Raises IdentificationError (one line) for an unreadable bag, a bag without actuator states,
    non-finite samples or a non-uniform sample period.
    """
    path = Path(path)
    try:
        bag = open_bag(path)
        topics = [t.name for t in bag.topics.values() if t.msgtype == _AS]
        if not topics:
            names = ', '.join(sorted(bag.topics)) or 'none'
            msg = f'{path}: no {_AS} topic (topics: {names})'
            raise IdentificationError(msg)
        topic = min(topics, key=lambda n: n.rsplit('/', 1)[-1] != 'actuator_state')
        raw = read_raw(bag, [topic])[topic]
        if not raw.data:
            msg = f'{path}: {topic} holds no messages'
            raise IdentificationError(msg)
        m = decode_messages(raw.data, _AS, bag.typestore)
    except BagError as exc:
        raise IdentificationError(str(exc)) from None
    ns = stamp_ns(m)
    order = np.argsort(ns, kind='stable')
    keep = order[np.concatenate(([True], np.diff(ns[order]) > 0))]
    ns = ns[keep]
    if ns.size < 3:
        msg = f'{path}: {ns.size} actuator states, too short to identify anything'
        raise IdentificationError(msg)
    cols = {k: np.asarray(m[k][keep], dtype=float) for k in ('theta', 'theta_dot', 'tau_m',
                                                           'tau_e')}
    for name, values in cols.items():
        if not np.all(np.isfinite(values)):
            msg = f'{path}: {np.count_nonzero(~np.isfinite(values))} non-finite {name} samples'
            raise IdentificationError(msg)
    t = (ns - ns[0]) * 1e-9
    dt = np.diff(t)
    T = float(np.median(dt))
    if not (T > 0.0 and np.all(np.abs(dt - T) <= 0.01 * T)):
        gaps = int(np.count_nonzero(np.abs(dt - T) > 0.01 * T))
        msg = (f'{path}: sample period not uniform ({gaps} of {dt.size} intervals differ from '
               f'{T:.6g} s by more than 1 %; a realtime run with lost states?)')
        raise IdentificationError(msg)
    saturated = np.asarray(m['saturated'][keep], dtype=bool)
    excluded = saturated | np.asarray(m['command_timeout'][keep], dtype=bool) \
        | np.asarray(m['environment_lost'][keep], dtype=bool)
    return ActuatorRecord(source=str(path), t=t, excluded=excluded, saturated=saturated,
                          **cols)
