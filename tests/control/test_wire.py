"""Raw CDR of the 2 kHz topics (mrfob_control.ros.wire) against rclpy's own serialization."""

from __future__ import annotations

import math
import random

import pytest

pytest.importorskip('rclpy', reason='needs rclpy and the built workspace (run: make test)')

from builtin_interfaces.msg import Time  # noqa: E402
from mrfob_control.ros.wire import codec_for, create_fast_publisher, \
    create_fast_subscription  # noqa: E402
from mrfob_interfaces.msg import (  # noqa: E402
    ActuatorState,
    ControllerState,
    EnvironmentState,
    SimGroundTruth,
    TorqueCommand,
    TorqueReference,
)
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

TYPES = [ActuatorState, ControllerState, EnvironmentState, SimGroundTruth, TorqueCommand,
         TorqueReference, Clock]
STRINGS = ['', 'a', 'mrfob', 'model', 'theta or tau_e not finite', 'théta', 'x' * 7]
FLOATS = [0.0, -0.0, 1.5, -2.75e-300, 1e308, math.inf, -math.inf, math.nan]


def _random_value(kind: str, rng: random.Random):
    if kind == 'double':
        return rng.choice(FLOATS + [rng.uniform(-50, 50)])
    if kind == 'boolean':
        return rng.random() < 0.5
    if kind == 'uint64':
        return rng.choice([0, 1, 2**64 - 1, rng.randrange(2**64)])
    if kind == 'string':
        return rng.choice(STRINGS)
    raise AssertionError(f'no generator for {kind}')


def _fill(msg, rng: random.Random):
    """Set every field of ``msg`` to a random value of its type (nested ones too)."""
    for name, kind in msg.get_fields_and_field_types().items():
        if kind == 'builtin_interfaces/Time':
            setattr(msg, name, Time(sec=rng.choice([0, -3, 2**31 - 1, rng.randrange(10**6)]),
                                    nanosec=rng.choice([0, 999_999_999,
                                                        rng.randrange(10**9)])))
        elif kind == 'std_msgs/Header':
            header = Header(frame_id=rng.choice(STRINGS))
            _fill(header, rng)
            setattr(msg, name, header)
        else:
            setattr(msg, name, _random_value(kind, rng))
    return msg


def _flat(msg) -> list:
    """Every leaf value of a message or view, NaN as a string (NaN != NaN)."""
    out = []
    for name in type(msg).get_fields_and_field_types() if hasattr(
            type(msg), 'get_fields_and_field_types') else msg.__slots__:
        value = getattr(msg, name)
        if hasattr(value, 'sec'):
            out += [value.sec, value.nanosec]
        elif hasattr(value, 'stamp'):
            out += [value.stamp.sec, value.stamp.nanosec, value.frame_id]
        elif isinstance(value, float) and math.isnan(value):
            out.append('nan')
        else:
            out.append(value)
    return out


@pytest.mark.parametrize('msg_type', TYPES, ids=lambda t: t.__name__)
def test_encode_and_decode_equal_rclpy_for_every_field(msg_type):
    """200 random messages each way: our bytes read by rclpy, rclpy's bytes read by us."""
    codec = codec_for(msg_type)
    assert codec is not None
    rng = random.Random(7)
    for _ in range(200):
        msg = _fill(msg_type(), rng)
        data = codec.encode(msg)
        assert _flat(deserialize_message(data, msg_type)) == _flat(msg)
        assert len(data) == len(serialize_message(msg))  # same layout, padding aside
        view = codec.decode(serialize_message(msg))
        assert _flat(view) == _flat(msg)
    # the all-empty-string case takes a view of the fixed layout, not rclpy's message
    assert not isinstance(codec.decode(serialize_message(msg_type())), msg_type)


def test_samples_off_the_fast_path_are_read_by_rclpy():
    """Trailing bytes or another encapsulation: rclpy's message, with the same fields."""
    codec = codec_for(ActuatorState)
    msg = _fill(ActuatorState(), random.Random(3))
    data = serialize_message(msg)
    for odd in (data + b'\x00\x00\x00\x00', b'\x00\x01\x00\x04' + data[4:]):
        out = codec.decode(odd)
        assert isinstance(out, ActuatorState)
        assert _flat(out) == _flat(msg)


def test_types_with_arrays_keep_rclpys_path():
    """Arrays (JointState) and octets (bytes in rclpy) are not packed here."""
    from std_msgs.msg import Byte

    assert codec_for(JointState) is None and codec_for(Byte) is None


def test_strings_read_as_rclpy_reads_them():
    """Invalid UTF-8 replaced, a string cut at its first NUL: what deserialize_message gives."""
    codec = codec_for(ControllerState)
    data = bytearray(serialize_message(ControllerState(mode='ab', fault='xyz')))
    i = bytes(data).index(b'ab\x00')
    data[i:i + 2] = b'\xff\xfe'
    j = bytes(data).index(b'xyz\x00')
    data[j + 1] = 0  # 'x', NUL, 'z'
    ours, theirs = codec.decode(bytes(data)), deserialize_message(bytes(data), ControllerState)
    assert (ours.mode, ours.fault) == (theirs.mode, theirs.fault) == ('\ufffd\ufffd', 'x')
    sent = ControllerState(mode='a\x00b')
    assert deserialize_message(codec.encode(sent), ControllerState).mode == \
        deserialize_message(serialize_message(sent), ControllerState).mode == 'a'


@pytest.mark.ros
def test_a_node_survives_a_malformed_sample_and_takes_the_next(ros):
    """Junk bytes on a fast subscription: dropped with an error; the next sample arrives."""
    from rclpy.node import Node

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node = ros.add(Node('wire_test', context=ros.context))
    got = []
    create_fast_subscription(node, TorqueCommand, 'wire_cmd', got.append, qos)
    raw = node.create_publisher(TorqueCommand, 'wire_cmd', qos)
    fast = create_fast_publisher(node, TorqueCommand, 'wire_cmd', qos)
    assert ros.spin_until(lambda: raw.get_subscription_count() == 1, 5.0)
    raw.publish(b'\x00\x01\x00\x00\x07')  # 1 byte of payload: not a TorqueCommand
    sent = TorqueCommand(tau_m=0.25)
    sent.header.stamp.sec, sent.state_stamp.nanosec = 12, 34
    fast.publish(sent)
    with pytest.raises(TypeError, match='Expected'):  # as rclpy's publish of a wrong type
        fast.publish(TorqueReference())
    assert ros.spin_until(lambda: got, 5.0)
    ros.spin_for(0.1)
    assert len(got) == 1
    assert (got[0].tau_m, got[0].header.stamp.sec, got[0].state_stamp.nanosec) == (0.25, 12, 34)
