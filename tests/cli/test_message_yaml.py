"""The message <-> YAML helpers of the stand-in (ros2_pip.message) on real message classes.

Expected texts are what rosidl_runtime_py 0.13 (Jazzy) prints for the same messages, written
out by hand from its rules (field order of the .msg file, ``yaml.dump`` block style).
"""

from __future__ import annotations

import pytest

pytest.importorskip('rclpy', reason='needs the ROS 2 message packages (run: make test)')
from ros2_pip.message import get_message, message_to_yaml, set_message_fields  # noqa: E402


def test_nested_message_in_msg_order():
    """A TorqueReference: header (stamp, frame_id) first, then tau_ref, as in its .msg file."""
    from mrfob_interfaces.msg import TorqueReference

    msg = TorqueReference(tau_ref=-0.125)
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 12, 345, 'joint'
    assert message_to_yaml(msg) == (
        'header:\n  stamp:\n    sec: 12\n    nanosec: 345\n  frame_id: joint\ntau_ref: -0.125\n')


def test_sequences_truncation_and_abbreviation():
    """Sequences become YAML lists, truncated with '...'; --no-arr abbreviates them."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    msg = Float64MultiArray(data=[1.0, 2.5, 3.0])
    msg.layout.dim = [MultiArrayDimension(label='x', size=3, stride=3)]
    assert message_to_yaml(msg) == (
        'layout:\n  dim:\n  - label: x\n    size: 3\n    stride: 3\n  data_offset: 0\n'
        'data:\n- 1.0\n- 2.5\n- 3.0\n')
    assert message_to_yaml(msg, truncate_length=2).endswith("data:\n- 1.0\n- 2.5\n- '...'\n")
    assert message_to_yaml(msg, no_arr=True) == (
        "layout:\n  dim: '<sequence type: std_msgs/msg/MultiArrayDimension, length: 1>'\n"
        "  data_offset: 0\ndata: '<sequence type: double, length: 3>'\n")


def test_strings_bytes_and_flow_style():
    """--no-str, byte characters and flow style follow rosidl_runtime_py.

    Its representer builds mappings without a flow style, so --flow-style puts only the
    sequences in flow style, as ros2cli does.
    """
    from std_msgs.msg import ByteMultiArray, Float64MultiArray, String

    assert message_to_yaml(String(data='hello')) == 'data: hello\n'
    assert message_to_yaml(String(data='hello'), no_str=True) == "data: '<string length: <5>>'\n"
    assert message_to_yaml(String(data='hello'), truncate_length=2) == 'data: he...\n'
    assert message_to_yaml(ByteMultiArray(data=[b'a', b'b'])).endswith('data:\n- a\n- b\n')
    assert message_to_yaml(String(data='x'), flow_style=True) == 'data: x\n'
    assert message_to_yaml(Float64MultiArray(data=[1.0, 2.5]), flow_style=True) == (
        'layout:\n  dim: []\n  data_offset: 0\ndata: [1.0, 2.5]\n')


def test_set_message_fields_nested_sequences_and_auto_stamp():
    """YAML values fill nested messages and message sequences; header: auto gives a setter."""
    from builtin_interfaces.msg import Time
    from rcl_interfaces.msg import ParameterEvent

    event = ParameterEvent()
    setters = set_message_fields(event, {
        'node': '/reference', 'stamp': 'now',
        'changed_parameters': [{'name': 'offset', 'value': {'type': 3, 'double_value': 0.5}}]},
        expand_time_now=True)
    assert event.node == '/reference'
    assert [(p.name, p.value.double_value) for p in event.changed_parameters] == [('offset', 0.5)]
    assert len(setters) == 1
    setters[0](Time(sec=7, nanosec=8))
    assert (event.stamp.sec, event.stamp.nanosec) == (7, 8)

    ref = get_message('mrfob_interfaces/TorqueReference')()
    assert len(set_message_fields(ref, {'header': 'auto', 'tau_ref': 1},
                                  expand_header_auto=True)) == 1
    assert ref.tau_ref == 1.0 and isinstance(ref.tau_ref, float)


def test_set_message_fields_and_get_message_errors():
    """An unknown field is an AttributeError, a non-mapping a TypeError, a bad name ValueError."""
    from mrfob_interfaces.msg import TorqueReference

    with pytest.raises(AttributeError, match="no attribute 'bogus'"):
        set_message_fields(TorqueReference(), {'bogus': 1})
    with pytest.raises(TypeError, match="Value '3' is expected to be a dictionary but is a int"):
        set_message_fields(TorqueReference(), {'header': 3})
    with pytest.raises(ValueError, match="Expected the full name of an interface, got 'x'"):
        get_message('x')
    with pytest.raises(ModuleNotFoundError):
        get_message('no_such_pkg/msg/X')
    with pytest.raises(AttributeError):
        get_message('std_msgs/msg/NoSuchMessage')
