"""Bulk numpy decoding equals rosbags' per-message deserialisation, field by field."""

from __future__ import annotations

from mrfob_tools.bag import (
    DecodeError,
    decode_messages,
    encode_messages,
    is_fixed_layout,
    mrfob_typestore,
    parameter_event,
    stamp_ns,
)
from mrfob_tools.bag.decode import _flatten
import numpy as np
import pytest

STORE = mrfob_typestore()
TYPES = ['mrfob_interfaces/msg/ActuatorState', 'mrfob_interfaces/msg/ControllerState',
         'mrfob_interfaces/msg/EnvironmentState', 'mrfob_interfaces/msg/SimGroundTruth',
         'mrfob_interfaces/msg/TorqueCommand', 'mrfob_interfaces/msg/TorqueReference',
         'rosgraph_msgs/msg/Clock']


def _random_message(msgtype: str, rng: np.random.Generator, strings: list[str]):
    """Build a rosbags message with random values in every field."""

    def build(typ):
        kwargs = {}
        for name, (node, desc) in STORE.fielddefs[typ][1]:
            if int(node) == 2:
                kwargs[name] = build(desc)
                continue
            kind = desc[0]
            if kind == 'string':
                kwargs[name] = strings[rng.integers(len(strings))]
            elif kind == 'bool':
                kwargs[name] = bool(rng.integers(2))
            elif kind.startswith('float'):
                kwargs[name] = float(rng.normal() * 10.0 ** rng.integers(-6, 6))
            elif kind == 'int32':
                kwargs[name] = int(rng.integers(-2**31, 2**31 - 1))
            elif kind in ('uint32', 'uint64'):
                kwargs[name] = int(rng.integers(0, 2**32 - 1)) * (2**31 if kind == 'uint64'
                                                                    else 1)
            else:
                kwargs[name] = int(rng.integers(0, 100))
        return STORE.types[typ](**kwargs)

    return build(msgtype)


def _get(obj, path: str):
    for part in path.split('.'):
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize('msgtype', TYPES)
@pytest.mark.parametrize('little_endian', [True, False])
def test_every_field_equals_rosbags(msgtype, little_endian):
    """For random values and mixed string lengths, each decoded field equals rosbags' value."""
    rng = np.random.default_rng(7)
    # 'model' and 'mrfob' share a length; 'none'/'dob'/'' do not; frame ids vary as well so
    # that messages of equal total length can have different layouts (regrouping path).
    strings = ['mrfob', 'model', 'none', 'dob', '', 'base_link']
    msgs = [_random_message(msgtype, rng, strings) for _ in range(400)]
    datas = [bytes(STORE.serialize_cdr(m, msgtype, little_endian=little_endian)) for m in msgs]
    out = decode_messages(datas, msgtype, STORE)
    objs = [STORE.deserialize_cdr(d, msgtype) for d in datas]
    for name, _ in _flatten(STORE, msgtype):
        expected = [_get(o, name) for o in objs]
        assert out[name].tolist() == expected, name
        assert out[name].shape == (400,)


def test_mixed_byte_orders_in_one_batch_keep_message_order():
    """Little- and big-endian messages interleaved decode to the values in input order."""
    msgtype = 'mrfob_interfaces/msg/TorqueReference'
    rng = np.random.default_rng(3)
    msgs = [_random_message(msgtype, rng, ['']) for _ in range(50)]
    datas = [bytes(STORE.serialize_cdr(m, msgtype, little_endian=bool(i % 2)))
             for i, m in enumerate(msgs)]
    out = decode_messages(datas, msgtype, STORE)
    assert out['tau_ref'].tolist() == [m.tau_ref for m in msgs]
    assert stamp_ns(out).tolist() == [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                                      for m in msgs]


def test_encode_messages_is_byte_identical_to_rosbags_serialisation():
    """encode_messages writes the same bytes as rosbags' serialize_cdr for the same values."""
    msgtype = 'mrfob_interfaces/msg/ControllerState'
    k = np.arange(100)
    fields = {'header.stamp.sec': k, 'header.stamp.nanosec': k * 7, 'tau_ref': np.sin(k),
              'tau_e': np.cos(k), 'stale_input': k % 2 == 0, 'tick': k * 3, 'mode': 'model',
              'omega_q': 125.6}
    datas = encode_messages(msgtype, 100, fields, STORE)
    for i in (0, 1, 57, 99):
        o = STORE.deserialize_cdr(datas[i], msgtype)
        assert bytes(STORE.serialize_cdr(o, msgtype)) == datas[i]
        assert (o.tau_ref, o.tick, o.mode, o.stale_input) == (np.sin(i), 3 * i, 'model',
                                                              i % 2 == 0)


def test_variable_layout_types_are_refused_and_short_messages_raise():
    """Sequences are not fixed-layout (DecodeError); a cut message raises DecodeError too."""
    assert not is_fixed_layout(STORE, 'rcl_interfaces/msg/ParameterEvent')
    assert is_fixed_layout(STORE, 'mrfob_interfaces/msg/ControllerState')
    with pytest.raises(DecodeError, match='sequence'):
        decode_messages([parameter_event(STORE, 0, '/x', {'P': 1.0})],
                        'rcl_interfaces/msg/ParameterEvent', STORE)
    data = encode_messages('mrfob_interfaces/msg/ControllerState', 1, {}, STORE)[0]
    with pytest.raises(DecodeError, match='shorter'):
        decode_messages([data[:40]], 'mrfob_interfaces/msg/ControllerState', STORE)


def test_empty_input_gives_empty_arrays():
    """No messages give one empty array per field."""
    out = decode_messages([], 'mrfob_interfaces/msg/SimGroundTruth', STORE)
    assert set(out) == {n for n, _ in _flatten(STORE, 'mrfob_interfaces/msg/SimGroundTruth')}
    assert all(v.size == 0 for v in out.values())
