"""Bulk numpy decoding of fixed-layout CDR messages (one array per field, no object per message).

A ROS 2 message is serialized as a 4-byte encapsulation header (byte 1: 0x01 little-endian
CDR, 0x00 big-endian) followed by its fields in definition order; each primitive of size s is
aligned to a multiple of s counted from the end of the header (XCDR1 as written by Fast DDS and
rosbags; bool/byte 1, int16 2, int32/uint32/float32 4, int64/uint64/float64 8), nested messages
add no alignment of their own, and a string is a uint32 length (including the NUL) aligned to 4
followed by its bytes. Messages whose fields are primitives, strings, nested messages and fixed
arrays of those therefore have one byte layout per set of string lengths.

:func:`decode_messages` groups the serialized messages by (length, byte order), derives the
field offsets of each group from the definition (rosbags typestore ``fielddefs``) and the
string lengths of its first message, checks that every message of the group has the same
string lengths (messages that differ are regrouped), and reads all fields of the group at once
through a numpy structured dtype with explicit offsets over the group's bytes. Types with
sequences (variable arrays) are not fixed-layout and raise DecodeError; decode those with
rosbags (``typestore.deserialize_cdr``) per message. The tests check every field against
rosbags' per-message deserialisation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rosbags.typesys.store import Typestore

from .errors import DecodeError

__all__ = ['decode_messages', 'is_fixed_layout', 'stamp_ns']

_PRIMITIVES = {
    'bool': '?', 'byte': 'u1', 'char': 'u1', 'octet': 'u1', 'uint8': 'u1', 'int8': 'i1',
    'uint16': 'u2', 'int16': 'i2', 'uint32': 'u4', 'int32': 'i4', 'uint64': 'u8',
    'int64': 'i8', 'float32': 'f4', 'float64': 'f8',
}
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4  # rosbags Nodetype values


def _flatten(store: Typestore, msgtype: str, prefix: str = '') -> list[tuple[str, str]]:
    """Return [(field path, primitive name or 'string')] of ``msgtype`` in wire order."""
    out = []
    try:
        fields = store.fielddefs[msgtype][1]
    except KeyError:
        msg = f'unknown message type {msgtype}'
        raise DecodeError(msg) from None
    for name, (node, desc) in fields:
        path = prefix + name
        node = int(node)
        if node == _BASE:
            out.append((path, _base(desc[0], msgtype, name)))
        elif node == _NAME:
            out.extend(_flatten(store, desc, path + '.'))
        elif node == _ARRAY:
            (sub_node, sub_desc), count = desc
            for i in range(count):
                if int(sub_node) == _BASE:
                    out.append((f'{path}[{i}]', _base(sub_desc[0], msgtype, name)))
                elif int(sub_node) == _NAME:
                    out.extend(_flatten(store, sub_desc, f'{path}[{i}].'))
                else:
                    raise DecodeError(f'{msgtype}.{name}: nested arrays are not fixed-layout')
        else:
            msg = f'{msgtype}.{name} is a sequence: not a fixed-layout message'
            raise DecodeError(msg)
    return out


def _base(kind: str, msgtype: str, name: str) -> str:
    if kind == 'string' or kind in _PRIMITIVES:
        return kind
    msg = f'{msgtype}.{name}: type {kind} is not supported by the bulk decoder'
    raise DecodeError(msg)


def is_fixed_layout(store: Typestore, msgtype: str) -> bool:
    """Return whether ``msgtype`` can be decoded by :func:`decode_messages`."""
    try:
        _flatten(store, msgtype)
    except DecodeError:
        return False
    return True


def _layout(fields, sample: bytes, order: str):
    """Return the offsets of ``fields`` in ``sample`` (None if it is too short).

    Numeric fields as (name, offset, dtype), strings as (name, offset, byte count), string
    length fields as (offset, value).
    """
    numeric, strings, lengths = [], [], []
    pos = 0
    body = len(sample) - 4
    for name, kind in fields:
        if kind == 'string':
            pos += -pos % 4
            if pos + 4 > body:
                return None
            n = int.from_bytes(sample[4 + pos:8 + pos], 'little' if order == '<' else 'big')
            lengths.append((4 + pos, n))
            strings.append((name, 8 + pos, max(n - 1, 0)))
            pos += 4 + n
        else:
            code = _PRIMITIVES[kind]
            size = int(code[1]) if code != '?' else 1
            pos += -pos % size
            numeric.append((name, 4 + pos, code if size == 1 else order + code))
            pos += size
        if pos > body:
            return None
    return numeric, strings, lengths


def decode_messages(datas: Sequence[bytes], msgtype: str, typestore: Typestore
                    ) -> dict[str, np.ndarray]:
    """Decode serialized messages of one fixed-layout type into one array per field.

    Parameters
    ----------
    datas : serialized CDR messages (bytes or memoryview), all of type ``msgtype``.
    msgtype : 'pkg/msg/Name'. typestore : holds the definition (e.g. ``Bag.typestore``).

    Returns
    -------
    {field path: array of len(datas)}; nested fields are dotted ('header.stamp.sec'), fixed
    array elements indexed ('x[0]'); numbers keep their ROS type (float64, uint64, bool ...),
    strings are numpy str arrays.

    Raises
    ------
    DecodeError : the type has sequences, or a message is shorter than its layout.
    """
    fields = _flatten(typestore, msgtype)
    n = len(datas)
    if n == 0:
        out = {}
        for name, kind in fields:
            out[name] = np.empty(0, dtype='U1' if kind == 'string' else _PRIMITIVES[kind])
        return out
    buf = np.frombuffer(b''.join(datas), dtype=np.uint8)
    lens = np.fromiter(map(len, datas), dtype=np.int64, count=n)
    if lens.min() < 4:
        msg = f'{msgtype}: a message is shorter than the 4-byte CDR header'
        raise DecodeError(msg)
    starts = np.zeros(n, dtype=np.int64)
    np.cumsum(lens[:-1], out=starts[1:])
    endian = buf[starts + 1]
    key = lens * 2 + (endian & 1)
    uniq = np.unique(key)
    pieces: dict[str, list] = {name: [] for name, _ in fields}
    index_parts = []
    pending = [(int(k), None) for k in uniq]
    while pending:
        k, idx = pending.pop()
        length = k // 2
        order = '<' if k & 1 else '>'
        if idx is None:
            idx = np.arange(n) if uniq.size == 1 else np.flatnonzero(key == k)
        if idx.size == n:
            rows = buf.reshape(n, length)
        else:  # join this group's messages (cheaper than a fancy-indexed gather of n x L)
            rows = np.frombuffer(b''.join([datas[i] for i in idx.tolist()]),
                                 dtype=np.uint8).reshape(idx.size, length)
        first = rows[0].tobytes()
        lay = _layout(fields, first, order)
        if lay is None:
            msg = f'{msgtype}: a message of {length} bytes is shorter than its layout'
            raise DecodeError(msg)
        numeric, strings, lengths = lay
        same = np.ones(idx.size, dtype=bool)
        for off, value in lengths:
            field_len = rows[:, off:off + 4].copy().view(order + 'u4')[:, 0]
            same &= field_len == value
        if not same.all():  # same total length, different string lengths: regroup the rest
            pending.append((k, idx[~same]))
            idx, rows = idx[same], rows[same]
        rec = np.ascontiguousarray(rows).reshape(-1)
        dt = np.dtype({'names': [f[0] for f in numeric], 'formats': [f[2] for f in numeric],
                       'offsets': [f[1] for f in numeric], 'itemsize': length})
        view = rec.view(dt)
        for name, _, _ in numeric:
            pieces[name].append(view[name])
        for name, off, size in strings:
            if size:
                s = rows[:, off:off + size].copy().view(f'S{size}')[:, 0]
                # few distinct values (modes, frame ids): decode each once
                values, inverse = np.unique(s, return_inverse=True)
                pieces[name].append(np.char.decode(values, 'utf-8')[inverse.reshape(-1)])
            else:
                pieces[name].append(np.full(idx.size, '', dtype='U1'))
        index_parts.append(idx)
    order_idx = np.concatenate(index_parts)
    out = {}
    for name, _ in fields:
        values = np.concatenate(pieces[name]) if len(pieces[name]) > 1 else pieces[name][0]
        if len(index_parts) > 1:
            arr = np.empty(n, dtype=values.dtype)
            arr[order_idx] = values
            values = arr
        out[name] = np.ascontiguousarray(values)
    return out


def stamp_ns(arrays: dict[str, np.ndarray], prefix: str = 'header.stamp') -> np.ndarray:
    """Return the builtin_interfaces/Time at ``prefix`` as int64 nanoseconds."""
    return (arrays[prefix + '.sec'].astype(np.int64) * 1_000_000_000
            + arrays[prefix + '.nanosec'].astype(np.int64))
