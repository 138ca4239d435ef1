"""CDR bytes of messages with sequences (JointState, Float64MultiArray, the mrfob arrays).

The 2 kHz N-joint topics carry sequences: rclpy converts such a message between its Python
object and C element by element, and :mod:`mrfob_control.ros.wire` packs flat messages only.
A message whose sequence lengths and strings stay the same from period to period (the joint
names, the labels of a command) has a fixed layout, so:

- :class:`Frame` holds one such message as bytes in a buffer; each numeric field (a scalar or a
  sequence) is a numpy view into it: fill the views, then publish ``frame.data()``. Building a
  frame computes the layout once (CDR alignment, little endian, as Fast DDS writes it);
  :meth:`Frame.set` rebuilds it when a string or a length changes (rarely).
- :func:`read` walks a sample once and returns a :class:`Sample` with the same kind of views
  (sequences as read-only numpy arrays, strings as str); a :class:`Reader` remembers the
  layout of the last sample and re-walks only when the non-numeric bytes differ.

Supported field types: the primitives, string, nested messages, and sequences (unbounded) of
those. ``tests/control/test_cdr.py`` checks both directions against rclpy's
``serialize_message`` / ``deserialize_message``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import struct
from typing import Any

import numpy as np

__all__ = ['Frame', 'Reader', 'Sample', 'read']


_CDR_LE = b'\x00\x01\x00\x00'
# rosidl primitive type -> (numpy dtype, size = CDR alignment [bytes])
_PRIMITIVES = {
    'double': ('<f8', 8), 'float': ('<f4', 4), 'boolean': ('?', 1), 'octet': ('u1', 1),
    'uint8': ('u1', 1), 'int8': ('i1', 1), 'char': ('u1', 1), 'int16': ('<i2', 2),
    'uint16': ('<u2', 2), 'int32': ('<i4', 4), 'uint32': ('<u4', 4), 'int64': ('<i8', 8),
    'uint64': ('<u8', 8),
}
_U32 = struct.Struct('<I')
_TYPES: dict[str, Any] = {}


def _nested(type_name: str):
    """Return the Python class of 'pkg/Name' (a nested field's type)."""
    cls = _TYPES.get(type_name)
    if cls is None:
        import importlib

        pkg, name = type_name.split('/')
        cls = _TYPES[type_name] = getattr(importlib.import_module(f'{pkg}.msg'), name)
    return cls


def _fields(msg_type) -> list[tuple[str, str]]:
    return list(msg_type.get_fields_and_field_types().items())


def _sequence(kind: str) -> str | None:
    return kind[9:-1] if kind.startswith('sequence<') and kind.endswith('>') else None


class Frame:
    """One message of ``msg_type`` with a fixed layout, as bytes with numpy views on its numbers.

    ``values`` gives every string (str, or a sequence of str for a string sequence) and the
    length of every numeric sequence (an int, or initial values) by dotted path
    (``'header.frame_id'``, ``'name'``, ``'position'``); unnamed strings are empty and unnamed
    sequences empty. Numeric fields are then ``frame[path]``: a 0-d or 1-d numpy array into the
    buffer.
    """

    def __init__(self, msg_type, values: Mapping[str, Any] | None = None) -> None:
        self.msg_type = msg_type
        self._values = dict(values or {})
        self._build()

    def _build(self) -> None:
        parts: list[bytes] = []  # the serialized bytes, built with zeros for the numbers
        spans: dict[str, tuple[str, int, int]] = {}  # path -> (dtype, offset, count)
        self._size = 0

        def put(raw: bytes) -> None:
            parts.append(raw)
            self._size += len(raw)

        def align(n: int) -> None:
            pad = -self._size % n
            if pad:
                put(b'\x00' * pad)

        def string(text: str) -> None:
            raw = text.encode()
            align(4)
            put(_U32.pack(len(raw) + 1) + raw + b'\x00')

        def walk(msg_type, prefix: str) -> None:
            for name, kind in _fields(msg_type):
                path = prefix + name
                element = _sequence(kind)
                given = self._values.get(path)
                if kind in _PRIMITIVES:
                    dtype, size = _PRIMITIVES[kind]
                    align(size)
                    spans[path] = (dtype, self._size, -1)
                    put(b'\x00' * size)
                elif kind == 'string':
                    string(given or '')
                elif element == 'string':
                    items = list(given or ())
                    align(4)
                    put(_U32.pack(len(items)))
                    for item in items:
                        string(item)
                elif element in _PRIMITIVES:
                    dtype, size = _PRIMITIVES[element]
                    count = given if isinstance(given, int) else len(given or ())
                    align(4)
                    put(_U32.pack(count))
                    if count:
                        align(size)
                    spans[path] = (dtype, self._size, count)
                    put(b'\x00' * (size * count))
                elif element is not None:  # a sequence of messages: each element's fields
                    items = list(given or ())
                    align(4)
                    put(_U32.pack(len(items)))
                    for i, item in enumerate(items):
                        for key, value in item.items():
                            self._values[f'{path}.{i}.{key}'] = value
                        walk(_nested(element), f'{path}.{i}.')
                else:
                    walk(_nested(kind), path + '.')

        walk(self.msg_type, '')
        self._buffer = bytearray(_CDR_LE + b''.join(parts))
        self._views = {}
        for path, (dtype, offset, count) in spans.items():
            view = np.frombuffer(self._buffer, dtype=dtype, count=1 if count < 0 else count,
                                 offset=4 + offset)
            self._views[path] = view if count >= 0 else view.reshape(())
        # numeric values given: a scalar's value, a sequence's values (an int is its length)
        for path, value in self._values.items():
            view = self._views.get(path)
            if view is not None and value is not None and (view.ndim == 0 or
                                                           not isinstance(value, int)):
                view[...] = value

    def __getitem__(self, path: str) -> np.ndarray:
        """Return the numpy view of numeric field ``path`` (writes go into the message)."""
        return self._views[path]

    def __contains__(self, path: str) -> bool:
        """Whether ``path`` is a numeric field of this frame."""
        return path in self._views

    def set(self, path: str, value: Any) -> None:
        """Change a string, a string sequence or a sequence's length (rebuilds the layout).

        The numbers are kept where the layout allows (same lengths); a new length starts
        the sequence at zeros.
        """
        if self._values.get(path) == value:
            return
        kept = {p: v.copy() for p, v in self._views.items()}
        self._values[path] = value
        self._build()
        for p, v in kept.items():
            if p in self._views and self._views[p].shape == v.shape:
                self._views[p][...] = v

    def value(self, path: str) -> Any:
        """Return the string (or strings) at ``path`` as set."""
        return self._values.get(path)

    def data(self) -> bytes:
        """Return the message's CDR bytes (for ``publisher.publish``)."""
        return bytes(self._buffer)


class Sample:
    """A message read off the wire: attributes by field name (nested: Sample)."""

    def __init__(self, **fields) -> None:
        self.__dict__.update(fields)

    def __repr__(self) -> str:
        return 'Sample(' + ', '.join(f'{k}={v!r}' for k, v in self.__dict__.items()) + ')'


# A leaf of a walked sample: (dotted path, what, payload offset, count, dtype, value)
# what: 'num' (a scalar), 'seq' (a numeric sequence), 'str', 'strs' (a string sequence),
# 'msgs' (a sequence of messages: value is the element count).
_Leaf = tuple


def _walk(msg_type, data: bytes) -> tuple[list[_Leaf], list[tuple[int, int]]]:
    """Walk ``data`` once: its leaves, and the byte ranges that are not numbers (merged).

    ValueError if ``data`` is not plain little-endian CDR of ``msg_type``.
    """
    if data[:4] != _CDR_LE:
        msg = 'not little-endian plain CDR'
        raise ValueError(msg)
    buf = memoryview(data)[4:]
    size = len(buf)
    at = 0
    leaves: list[_Leaf] = []
    fixed: list[list[int]] = []

    def keep(start: int, end: int) -> None:
        if fixed and fixed[-1][1] == start:
            fixed[-1][1] = end
        else:
            fixed.append([start, end])

    def u32() -> int:
        nonlocal at
        at += -at % 4
        if at + 4 > size:
            msg = 'truncated'
            raise ValueError(msg)
        keep(at, at + 4)
        at += 4
        return _U32.unpack_from(buf, at - 4)[0]

    def string() -> str:
        nonlocal at
        n = u32()
        if n < 1 or at + n > size:
            msg = 'bad string length'
            raise ValueError(msg)
        keep(at, at + n)
        at += n
        return bytes(buf[at - n:at - 1]).split(b'\0', 1)[0].decode('utf-8', 'replace')

    def numbers(kind: str, count: int) -> tuple[int, str]:
        nonlocal at
        dtype, width = _PRIMITIVES[kind]
        if count:
            at += -at % width
        start = at
        at += width * count
        if at > size:
            msg = 'truncated'
            raise ValueError(msg)
        return start, dtype

    def walk(msg_type, prefix: str) -> None:
        for name, kind in _fields(msg_type):
            path = prefix + name
            element = _sequence(kind)
            if kind in _PRIMITIVES:
                start, dtype = numbers(kind, 1)
                leaves.append((path, 'num', start, 1, dtype, None))
            elif kind == 'string':
                leaves.append((path, 'str', 0, 0, '', string()))
            elif element == 'string':
                leaves.append((path, 'strs', 0, 0, '', tuple(string() for _ in range(u32()))))
            elif element in _PRIMITIVES:
                count = u32()
                start, dtype = numbers(element, count)
                leaves.append((path, 'seq', start, count, dtype, None))
            elif element is not None:
                count = u32()
                leaves.append((path, 'msgs', 0, count, '', count))
                for i in range(count):
                    walk(_nested(element), f'{path}.{i}.')
            else:
                walk(_nested(kind), path + '.')

    walk(msg_type, '')
    if size - at > 3:  # more than trailing padding: not this type
        msg = f'{size - at} bytes left over'
        raise ValueError(msg)
    return leaves, [(a, b) for a, b in fixed]


_SCALARS = {dtype: struct.Struct('<' + {'<f8': 'd', '<f4': 'f', '?': '?', 'u1': 'B', 'i1': 'b',
                                          '<i2': 'h', '<u2': 'H', '<i4': 'i', '<u4': 'I',
                                          '<i8': 'q', '<u8': 'Q'}[dtype])
            for dtype, _ in _PRIMITIVES.values()}


def _value(leaf: _Leaf, data: bytes):
    path, what, start, count, dtype, value = leaf
    if what == 'num':
        return _SCALARS[dtype].unpack_from(data, 4 + start)[0]
    if what == 'seq':
        return np.frombuffer(data, dtype=dtype, count=count, offset=4 + start)
    return value


def _tree(leaves: list[_Leaf], data: bytes, prefix: str = '') -> Sample:
    """Nest leaves whose path starts with ``prefix`` into Samples."""
    root: dict = {}
    for leaf in leaves:
        path = leaf[0]
        if not path.startswith(prefix) or leaf[1] == 'msgs':
            continue
        parts = path[len(prefix):].split('.')
        node = root
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = _value(leaf, data)
    counts = {leaf[0][len(prefix):]: leaf[5] for leaf in leaves
              if leaf[1] == 'msgs' and leaf[0].startswith(prefix)}

    def build(node: dict, path: str):
        if path in counts:
            return tuple(build(node.get(str(i), {}), f'{path}.{i}')
                         for i in range(counts[path]))
        return Sample(**{k: build(v, f'{path}.{k}'.lstrip('.')) if isinstance(v, dict) else v
                         for k, v in node.items()})

    out = {k: build(v, k) if isinstance(v, dict) else v for k, v in root.items()}
    for path in counts:  # sequences of messages at the top, also empty ones
        if '.' not in path:
            out[path] = build(root.get(path, {}), path)
    return Sample(**out)


def read(msg_type, data: bytes) -> Sample:
    """Return the whole sample of ``data`` (ValueError if it is not ``msg_type``'s CDR)."""
    leaves, _ = _walk(msg_type, data)
    return _tree(leaves, data)


class Reader:
    """Read the fields ``wanted`` (dotted paths) of samples of one type.

    Fast while the layout of the last sample fits (same length, same strings and sequence
    lengths): no walk, one struct call per wanted field.

    ``reader(data)`` returns their values in order: numbers as Python scalars, numeric
    sequences as tuples (one struct call each: cheaper than a numpy view for a few joints),
    strings as str, string sequences as tuples, a sequence of messages as a tuple of
    :class:`Sample`. ValueError if ``data`` is not this type's CDR.
    """

    def __init__(self, msg_type, wanted: Sequence[str]) -> None:
        self.msg_type = msg_type
        self.wanted = tuple(wanted)
        self.walks = 0  # samples that needed a full walk (a new layout)
        self._size = -1
        self._fixed: list[tuple[int, int, bytes]] = []
        self._plan: list = []

    def __call__(self, data: bytes) -> tuple:
        """Return the wanted values of ``data``."""
        if len(data) != self._size or any(data[a:b] != raw for a, b, raw in self._fixed):
            self._learn(data)
        out = []
        for kind, arg, at in self._plan:
            if kind == 0:  # a scalar
                out.append(arg.unpack_from(data, at)[0])
            elif kind == 1:  # a numeric sequence (a tuple): one struct call
                out.append(arg.unpack_from(data, at))
            elif kind == 2:  # a string, or strings
                out.append(arg)
            else:  # a sequence of messages (flat elements)
                out.append(_elements(arg, data))
        return tuple(out)

    def _learn(self, data: bytes) -> None:
        leaves, fixed = _walk(self.msg_type, data)
        self.walks += 1
        by_path = {leaf[0]: leaf for leaf in leaves}
        plan = []
        for path in self.wanted:
            leaf = by_path.get(path)
            if leaf is None:
                msg = f'{self.msg_type.__name__} has no field {path!r}'
                raise ValueError(msg)
            _, what, start, count, dtype, value = leaf
            if what in ('num', 'seq'):
                code = _SCALARS[dtype].format[1:]
                plan.append((0 if what == 'num' else 1, struct.Struct(f'<{count}{code}'),
                             4 + start))
            elif what == 'msgs':
                inner = [x for x in leaves if x[0].startswith(path + '.')]
                plan.append((3, (path, value, inner), 0))
            else:
                plan.append((2, value, 0))
        self._plan = plan
        self._fixed = [(4 + a, 4 + b, bytes(data[4 + a:4 + b])) for a, b in fixed]
        self._size = len(data)


def _elements(arg, data: bytes) -> tuple:
    """Return the elements of a sequence of messages as Samples."""
    path, count, inner = arg
    out = []
    for i in range(count):
        prefix = f'{path}.{i}.'
        out.append(Sample(**{leaf[0][len(prefix):]: _value(leaf, data) for leaf in inner
                             if leaf[0].startswith(prefix)}))
    return tuple(out)
