"""The 2 kHz topics on the wire: CDR bytes packed and unpacked with one ``struct`` call.

rclpy converts every message it publishes or takes between the Python object and C through
per-field Python attribute calls, and builds a new message object (with nested Header and Time
objects) for every sample it delivers. ``benchmarks/bench_wire.py`` measures both paths side by
side: rclpy's deserialization of an ActuatorState costs 6x this module's decode, and one
publish and take in one process about 1.8x the raw bytes'. With four nodes exchanging 7
messages per 2 kHz period, that conversion was the largest single cost of a lockstep period.
rosbags' CDR codec does the same job in pure Python (3 us per message) but is a tools
dependency the controller must not need on a robot.

So the nodes publish and take the flat mrfob messages (primitive fields, ``std_msgs/Header``,
``builtin_interfaces/Time``) as raw CDR: :class:`Codec` derives the layout of a message type
from its rosidl introspection (``get_fields_and_field_types``, i.e. the ``.msg`` file) with
the CDR alignment rules, and packs or unpacks it with one precompiled ``struct.Struct``.
Strings (``frame_id``, ``ControllerState.mode``) are packed with their lengths (one layout
per set of lengths, cached). A sample that is not plain little-endian CDR of the type (a
big-endian peer, trailing padding) goes through rclpy's own conversion, so every valid message
is read exactly; one that is not valid at all is dropped with a one-line error (the node keeps
running). tests/control/test_wire.py checks both directions against rclpy's
``serialize_message`` / ``deserialize_message``. Types with arrays or nested types other than
Header and Time (JointState, Float64MultiArray) keep rclpy's ordinary publisher and
subscription.

What a fast subscription hands its callback is a view with the message's field names
(``msg.header.stamp.sec``, ``msg.theta``: :class:`Header`, :class:`Stamp`), not a rosidl
message object; the nodes only read fields.
"""

from __future__ import annotations

from collections.abc import Callable
from operator import attrgetter
import struct
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message
import std_msgs.msg

__all__ = ['Codec', 'Header', 'Stamp', 'codec_for', 'create_fast_publisher',
           'create_fast_subscription', 'destroy_publisher']

# rosidl primitive type -> (struct code, size = CDR alignment [bytes])
_PRIMITIVES = {
    'double': ('d', 8), 'float': ('f', 4), 'boolean': ('?', 1),  # octet: bytes in rclpy
    'int8': ('b', 1), 'uint8': ('B', 1), 'int16': ('h', 2), 'uint16': ('H', 2),
    'int32': ('i', 4), 'uint32': ('I', 4), 'int64': ('q', 8), 'uint64': ('Q', 8),
}
_TIME = 'builtin_interfaces/Time'
_HEADER = 'std_msgs/Header'
_NESTED = {_TIME: Time, _HEADER: std_msgs.msg.Header}
_MAX_LAYOUTS = 64  # string-length combinations kept per type
_CDR_LE = b'\x00\x01\x00\x00'  # encapsulation: plain CDR, little endian (what Fast DDS writes)


class Stamp:
    """A builtin_interfaces/Time as read off the wire (sec, nanosec)."""

    __slots__ = ('sec', 'nanosec')

    def __init__(self, sec: int, nanosec: int) -> None:
        self.sec, self.nanosec = sec, nanosec


class Header:
    """A std_msgs/Header as read off the wire."""

    __slots__ = ('stamp', 'frame_id')

    def __init__(self, stamp: Stamp) -> None:
        self.stamp, self.frame_id = stamp, ''


def _leaves(msg_type, prefix: str = '') -> list[tuple[str, str]] | None:
    """Return the message's leaves [(dotted path, rosidl type)] in CDR order, or None.

    Flat messages only: primitives, strings, and nested messages of those (Header, Time).
    """
    out = []
    for name, kind in msg_type.get_fields_and_field_types().items():
        path = prefix + name
        if kind in _PRIMITIVES or kind == 'string':
            out.append((path, kind))
        elif kind in _NESTED:
            out.extend(_leaves(_NESTED[kind], path + '.'))
        else:  # arrays, sequences, bounded strings, other nested types: rclpy's path
            return None
    return out


class _Layout:
    """The CDR layout of a message's leaves for given string lengths (bytes, NUL excluded)."""

    def __init__(self, leaves, lengths: tuple[int, ...]) -> None:
        fmt, offset, strings = ['<'], 0, iter(lengths)
        self.next_length_at = None  # offset of the first string beyond ``lengths``
        for _, kind in leaves:
            code, size = _PRIMITIVES.get(kind, ('I', 4))  # a string: its uint32 length first
            pad = -offset % size
            if pad:
                fmt.append(f'{pad}x')
            offset += pad
            if kind == 'string':
                n = next(strings, None)
                if n is None:  # a prefix: where the next string's length is, and no more
                    self.next_length_at = offset
                    break
                fmt.append(f'I{n + 1}s')  # length with the NUL ('s' pads the bytes with it)
                offset += 4 + n + 1
            else:
                fmt.append(code)
                offset += size
        self.struct = struct.Struct(''.join(fmt))


class Codec:
    """Raw CDR of one flat message type (see the module docstring)."""

    def __init__(self, msg_type, leaves) -> None:
        self.msg_type = msg_type
        paths = [path for path, _ in leaves]
        self._leaves = leaves
        self._get = attrgetter(*paths) if len(paths) > 1 else \
            (lambda m, g=attrgetter(paths[0]): (g(m),))
        self._strings = [i for i, (_, kind) in enumerate(leaves) if kind == 'string']
        # per string lengths (and, for fewer lengths than strings, the prefix up to the next)
        self._layouts: dict[tuple[int, ...], _Layout] = {}
        self._fields = list(msg_type.get_fields_and_field_types().items())
        self._empty = self._layout((0,) * len(self._strings)).struct
        self._empty_size = 4 + self._empty.size
        # where each string's CDR length sits in the values unpacked with every string empty
        self._length_at = [i + k for k, i in enumerate(self._strings)]
        # Taking: the values are read into a view of the top-level fields (slots: cheap to
        # build and to read).
        self.view = type(msg_type.__name__ + 'View', (), {
            '__slots__': tuple(name for name, _ in self._fields),
            '__repr__': lambda v: f'{msg_type.__name__}View(' + ', '.join(
                f'{n}={getattr(v, n)!r}' for n, _ in self._fields) + ')'})

    def _layout(self, lengths: tuple[int, ...]) -> _Layout:
        layout = self._layouts.get(lengths)
        if layout is None:  # a handful per type: strings rarely change length
            if len(self._layouts) > _MAX_LAYOUTS:  # junk lengths must not grow memory
                self._layouts.clear()
            layout = self._layouts[lengths] = _Layout(self._leaves, lengths)
        return layout

    @property
    def leaves(self) -> tuple[str, ...]:
        """The dotted paths of the message's leaves, in the order :meth:`pack` takes them."""
        return tuple(path for path, _ in self._leaves)

    def encode(self, msg) -> bytes:
        """Return the CDR bytes of ``msg``."""
        return self.pack(self._get(msg))

    def stamped_packer(self):
        """Return ``pack(sec, nanosec, *fields)``: one struct call, the fields in .msg order.

        For a message whose one string is an empty ``header.frame_id`` (header first).
        """
        paths = self.leaves
        if paths[:3] != ('header.stamp.sec', 'header.stamp.nanosec', 'header.frame_id') or \
                len(self._strings) != 1:
            msg = f'{self.msg_type.__name__} is not a message with a header and no other string'
            raise ValueError(msg)
        packed = self._layout((0,)).struct.pack

        def pack(sec, nanosec, *fields) -> bytes:
            return _CDR_LE + packed(sec, nanosec, 1, b'', *fields)

        return pack

    def pack(self, values) -> bytes:
        """Return the CDR bytes of a message whose leaves (:attr:`leaves`) have ``values``.

        The hot paths' way to publish: no message object is filled or read.
        """
        if not self._strings:
            return _CDR_LE + self._empty.pack(*values)
        values = list(values)
        lengths = []
        for i in reversed(self._strings):
            raw = values[i].encode().split(b'\0', 1)[0]  # rclpy: up to the first NUL
            values[i:i + 1] = (len(raw) + 1, raw)
            lengths.append(len(raw))
        return _CDR_LE + self._layout(tuple(reversed(lengths))).struct.pack(*values)

    def _lengths(self, data: bytes) -> tuple[int, ...] | None:
        """Return the string lengths of ``data``, None if it is not plain CDR of the type."""
        lengths: tuple[int, ...] = ()
        for _ in self._strings:
            at = 4 + self._layout(lengths).next_length_at  # a prefix: stops at that string
            if at + 4 > len(data):
                return None
            n = int.from_bytes(data[at:at + 4], 'little') - 1
            if n < 0:
                return None
            lengths += (n,)
        return lengths

    def decode(self, data: bytes) -> Any:
        """Return a view of ``data`` (rclpy's message if it is not plain little-endian CDR)."""
        if data[:4] != _CDR_LE:
            return deserialize_message(data, self.msg_type)
        values = None
        if len(data) == self._empty_size:  # the usual case: every string empty
            values = self._empty.unpack_from(data, 4)
            for i in self._length_at:
                if values[i] != 1:  # alignment padding hid a short string
                    values = None
                    break
        if values is None:
            lengths = self._lengths(data)
            layout = None if lengths is None else self._layout(lengths).struct
            if layout is None or len(data) != 4 + layout.size:
                return deserialize_message(data, self.msg_type)
            values = layout.unpack_from(data, 4)
        out = self.view.__new__(self.view)
        i = 0
        for name, kind in self._fields:
            if kind == _HEADER:  # stamp, frame_id length, frame_id
                header = Header(Stamp(values[i], values[i + 1]))
                if values[i + 2] != 1:
                    header.frame_id = _text(values[i + 3])
                setattr(out, name, header)
                i += 4
            elif kind == _TIME:
                setattr(out, name, Stamp(values[i], values[i + 1]))
                i += 2
            elif kind == 'string':
                setattr(out, name, _text(values[i + 1]))
                i += 2
            else:
                setattr(out, name, values[i])
                i += 1
        return out


def _text(raw: bytes) -> str:
    """Return a CDR string's bytes as rclpy reads them (to the first NUL, bad UTF-8 replaced)."""
    return raw.split(b'\0', 1)[0].decode('utf-8', 'replace')


_CODECS: dict[type, Codec | None] = {}


def codec_for(msg_type) -> Codec | None:
    """Return the Codec of ``msg_type`` (cached), or None if it is not a flat message."""
    if msg_type not in _CODECS:
        leaves = _leaves(msg_type)
        _CODECS[msg_type] = None if leaves is None else Codec(msg_type, leaves)
    return _CODECS[msg_type]


class _FastPublisher:
    """A publisher whose ``publish(msg)`` sends the message as raw CDR bytes."""

    def __init__(self, publisher, codec: Codec) -> None:
        self.publisher = publisher
        self._codec = codec

    def publish(self, msg) -> None:
        if not isinstance(msg, self._codec.msg_type):  # as rclpy's publish
            raise TypeError(f'Expected {self._codec.msg_type}, got {type(msg)}')
        self.publisher.publish(self._codec.encode(msg))

    def __getattr__(self, name: str):  # topic_name, handle, get_subscription_count, ...
        if name == 'publisher':  # not set yet (copy, pickle): no recursion
            raise AttributeError(name)
        return getattr(self.publisher, name)


def create_fast_publisher(node, msg_type, topic: str, qos, **kwargs):
    """``node.create_publisher`` with raw CDR publishing for a flat ``msg_type``.

    Returns the node's own publisher for a type off the fast path; destroy either with
    :func:`destroy_publisher`.
    """
    publisher = node.create_publisher(msg_type, topic, qos, **kwargs)
    codec = codec_for(msg_type)
    return publisher if codec is None else _FastPublisher(publisher, codec)


def destroy_publisher(node, publisher) -> None:
    """Destroy a publisher made by :func:`create_fast_publisher`."""
    node.destroy_publisher(getattr(publisher, 'publisher', publisher))


def create_fast_subscription(node, msg_type, topic: str, callback: Callable[[Any], None],
                             qos, **kwargs):
    """``node.create_subscription`` taking raw CDR for a flat ``msg_type``.

    The callback gets a view with the message's field names (rclpy's message off the fast
    path).
    """
    codec = codec_for(msg_type)
    if codec is None:
        return node.create_subscription(msg_type, topic, callback, qos, **kwargs)
    decode, logger = codec.decode, node.get_logger()

    def take(data: bytes) -> None:
        try:
            msg = decode(data)
        except Exception as exc:  # noqa: BLE001  (a malformed sample must not stop the node)
            logger.error(f'{topic}: dropped a sample that is not a valid '
                         f'{msg_type.__name__} ({len(data)} bytes: {exc})',
                         throttle_duration_sec=1.0)
            return
        callback(msg)

    return node.create_subscription(msg_type, topic, take, qos, raw=True, **kwargs)
