"""Serialized messages and bags from arrays (synthetic runs for tests, benchmarks and demos).

:func:`encode_messages` is the inverse of :func:`~mrfob_tools.bag.decode.decode_messages`:
one message is serialized by rosbags (``serialize_cdr``) as a template, copied n times and the
numeric fields are written through the same structured dtype the decoder uses. String fields
must be constant over the batch (their length fixes the layout). :func:`write_run_bag` writes
a bag with the mrfob topics of a synthetic run through :class:`~mrfob_tools.bag.BagWriter`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from rosbags.typesys.store import Typestore

from .decode import _flatten, _layout
from .typestore import mrfob_typestore
from .writer import BagWriter

__all__ = ['encode_messages', 'parameter_event', 'write_run_bag']


def _build(store: Typestore, msgtype: str, values: Mapping[str, object], prefix: str = ''):
    cls = store.types[msgtype]
    kwargs = {}
    for name, (node, desc) in store.fielddefs[msgtype][1]:
        path = prefix + name
        if int(node) == 1:
            kind = desc[0]
            default = '' if kind == 'string' else (False if kind == 'bool' else 0)
            v = values.get(path, default)
            if kind == 'bool':
                v = bool(v)
            elif kind == 'string':
                v = str(v)
            elif kind.startswith(('float',)):
                v = float(v)
            else:
                v = int(v)
            kwargs[name] = v
        elif int(node) == 2:
            kwargs[name] = _build(store, desc, values, path + '.')
        else:
            msg = f'{msgtype}.{name}: only primitives, strings and nested messages'
            raise ValueError(msg)
    return cls(**kwargs)


def encode_messages(msgtype: str, n: int, fields: Mapping[str, object],
                    typestore: Typestore | None = None) -> list[bytes]:
    """Return n serialized (little-endian CDR) messages with the given field values.

    ``fields`` maps dotted field paths ('header.stamp.sec', 'tau_ref') to scalars or arrays
    of length n; strings must be scalars. Missing fields are 0 / '' / False.
    """
    store = typestore or mrfob_typestore()
    first = {k: (v[0] if isinstance(v, np.ndarray | Sequence) and not isinstance(v, str)
                 else v) for k, v in fields.items()}
    template = bytes(store.serialize_cdr(_build(store, msgtype, first), msgtype))
    numeric, _, _ = _layout(_flatten(store, msgtype), template, '<')
    length = len(template)
    buf = np.frombuffer(template * n, dtype=np.uint8).copy()
    dt = np.dtype({'names': [f[0] for f in numeric], 'formats': [f[2] for f in numeric],
                   'offsets': [f[1] for f in numeric], 'itemsize': length})
    view = buf.view(dt)
    for name, value in fields.items():
        if name in dt.names:
            view[name] = value
    raw = buf.tobytes()
    return [raw[i:i + length] for i in range(0, n * length, length)]


def parameter_event(store: Typestore, stamp_ns: int, node: str,
                    changed: Mapping[str, float | str | bool | int] | None = None,
                    new: Mapping[str, float | str | bool | int] | None = None) -> bytes:
    """Return a serialized rcl_interfaces/ParameterEvent with the given parameters."""
    T = store.types
    Time = T['builtin_interfaces/msg/Time']

    def param(name, value):
        kw = {'type': 0, 'bool_value': False, 'integer_value': 0, 'double_value': 0.0,
              'string_value': '', 'byte_array_value': np.zeros(0, np.uint8),
              'bool_array_value': np.zeros(0, bool), 'integer_array_value': np.zeros(0, np.int64),
              'double_array_value': np.zeros(0), 'string_array_value': []}
        if isinstance(value, bool):
            kw.update(type=1, bool_value=value)
        elif isinstance(value, int):
            kw.update(type=2, integer_value=value)
        elif isinstance(value, float):
            kw.update(type=3, double_value=value)
        else:
            kw.update(type=4, string_value=str(value))
        return T['rcl_interfaces/msg/Parameter'](
            name=name, value=T['rcl_interfaces/msg/ParameterValue'](**kw))

    msg = T['rcl_interfaces/msg/ParameterEvent'](
        stamp=Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000),
        node=node,
        new_parameters=[param(k, v) for k, v in (new or {}).items()],
        changed_parameters=[param(k, v) for k, v in (changed or {}).items()],
        deleted_parameters=[])
    return bytes(store.serialize_cdr(msg, 'rcl_interfaces/msg/ParameterEvent'))


def _stamps(t_ns: np.ndarray) -> dict[str, np.ndarray]:
    return {'header.stamp.sec': t_ns // 1_000_000_000,
            'header.stamp.nanosec': t_ns % 1_000_000_000}


def write_run_bag(path: Path | str, t: np.ndarray, controller: Mapping[str, object], *,
                  ground_truth: Mapping[str, object] | None = None,
                  ground_truth_t: np.ndarray | None = None,
                  environment: Mapping[str, object] | None = None,
                  parameter_events: Sequence[tuple[float, str, dict]] = (),
                  t0_ns: int = 1_000_000_000, storage: str = 'mcap',
                  typestore: Typestore | None = None, **writer_options) -> Path:
    """Write a bag of a synthetic run sampled at times ``t`` [s] (header stamp t0_ns + t).

    ``controller`` / ``ground_truth`` / ``environment``: ControllerState / SimGroundTruth /
    EnvironmentState field values (scalars or arrays like ``t``); a string field that changes
    (e.g. ``mode``) is written in runs of constant value. ``ground_truth_t``: the ground
    truth's own times [s] (as many as ``t``; default ``t``), e.g. the plant's period starts a
    loop latency before the controller's ticks in real time. ``parameter_events``:
    (t [s], node, {name: value}) changes published on /parameter_events. Bag timestamps equal
    the header stamps. Returns the bag path.
    """
    store = typestore or mrfob_typestore()

    def stamps_of(times) -> np.ndarray:
        return t0_ns + np.round(np.asarray(times) * 1e9).astype(np.int64)

    t_ns = stamps_of(t)
    gt_ns = t_ns if ground_truth_t is None else stamps_of(ground_truth_t)
    n = t_ns.size
    with BagWriter(path, storage=storage, typestore=store, **writer_options) as w:
        streams = []
        for topic, msgtype, values, stamps in (
                ('/controller_state', 'mrfob_interfaces/msg/ControllerState', controller,
                 t_ns),
                ('/sim_ground_truth', 'mrfob_interfaces/msg/SimGroundTruth', ground_truth,
                 gt_ns),
                ('/environment_state', 'mrfob_interfaces/msg/EnvironmentState', environment,
                 t_ns)):
            if values is None:
                continue
            conn = w.add_connection(topic, msgtype)
            streams.append((conn, stamps, _encode_runs(msgtype, n, {**values, **_stamps(stamps)},
                                                       store)))
        events = []
        if parameter_events:
            pe = w.add_connection('/parameter_events', 'rcl_interfaces/msg/ParameterEvent')
            for t_ev, node, changed in parameter_events:
                stamp = t0_ns + int(round(t_ev * 1e9))
                events.append((stamp, parameter_event(store, stamp, node, changed)))
        k = 0
        for i in range(n):
            while k < len(events) and events[k][0] <= t_ns[i]:
                w.write(pe, events[k][0], events[k][1])
                k += 1
            for conn, stamps, datas in streams:
                w.write(conn, int(stamps[i]), datas[i])
        for stamp, data in events[k:]:
            w.write(pe, stamp, data)
    return Path(path)


def _encode_runs(msgtype: str, n: int, values: Mapping[str, object],
                 store: Typestore) -> list[bytes]:
    strings = {k: np.asarray(v) for k, v in values.items()
               if isinstance(v, np.ndarray) and v.dtype.kind in 'US'}
    if not strings:
        return encode_messages(msgtype, n, values, store)
    key = np.stack([strings[k] for k in strings], axis=1) if len(strings) > 1 \
        else next(iter(strings.values()))[:, None]
    change = np.flatnonzero(np.any(key[1:] != key[:-1], axis=1)) + 1
    bounds = [0, *change.tolist(), n]
    out = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        part = {k: (v[a:b] if isinstance(v, np.ndarray) and v.shape == (n,) else v)
                for k, v in values.items()}
        for k in strings:
            part[k] = str(strings[k][a])
        out += encode_messages(msgtype, b - a, part, store)
    return out
