"""Messages as YAML and YAML into messages, for ``ros2 topic echo`` and ``ros2 topic pub``.

rosidl_runtime_py (which ros2cli uses for this) is not on PyPI, so its three functions are
written again here from each message class's ``get_fields_and_field_types()`` (field name ->
type string such as ``double``, ``double[3]``, ``sequence<double, 5>``, ``std_msgs/Header``):

- :func:`message_to_yaml`: rosidl_runtime_py 0.13 (Jazzy) ``convert.message_to_yaml`` /
  ``message_to_ordereddict``: fields in .msg order, ``yaml.dump(..., allow_unicode=True,
  width=sys.maxsize, default_flow_style=flow_style)``, bytes as characters, numpy numbers as
  Python numbers, ``truncate_length`` (``'...'`` appended), ``no_arr`` (``<array type:
  double[3]>``, ``<sequence type: double, length: 5>``, ``<sequence type: double[5], length:
  2>``), ``no_str`` (``<string length: <N>>``).
- :func:`set_message_fields`: ``set_message.set_message_fields`` with ``expand_header_auto``
  (``header: auto``) and ``expand_time_now`` (a ``builtin_interfaces/Time`` field ``now``); the
  element class of a sequence or array of messages comes from its type string here (rosidl
  uses the class's ``SLOT_TYPES``).
- :func:`get_message`: ``utilities.get_message`` (``pkg/msg/Name`` or ``pkg/Name``).

The output is meant to be identical to rosidl_runtime_py's; only the way the field types are
found differs (type strings instead of ``SLOT_TYPES``, which need rosidl_parser).
"""

from __future__ import annotations

import array
from collections import OrderedDict
from functools import partial
import importlib
import sys
from typing import Any

import yaml

__all__ = ['get_message', 'message_to_ordereddict', 'message_to_yaml', 'set_message_fields']


class _Dumper(yaml.Dumper):
    """``yaml.Dumper`` that writes an OrderedDict as a plain mapping in its own order."""


def _represent_ordereddict(dumper: yaml.Dumper, data: OrderedDict) -> yaml.nodes.MappingNode:
    items = [(dumper.represent_data(k), dumper.represent_data(v)) for k, v in data.items()]
    return yaml.nodes.MappingNode('tag:yaml.org,2002:map', items)


_Dumper.add_representer(OrderedDict, _represent_ordereddict)


def get_message(identifier: str):
    """Message class of ``pkg/msg/Name`` (or ``pkg/Name``).

    Raises
    ------
    ValueError, ModuleNotFoundError, AttributeError
        Not a message name, no such package, no such message (as rosidl_runtime_py).
    """
    parts = identifier.split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"Expected the full name of an interface, got '{identifier}'")
    cls = getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    if not hasattr(cls, 'get_fields_and_field_types'):
        raise ValueError(f"Expected the full name of a message, got '{identifier}'")
    return cls


# --------------------------------------------------------------------------- type strings


def _split_type(type_string: str) -> tuple[str, str, int | None]:
    """(kind, element type, size or bound) of a field type string; kind: '', array, sequence."""
    if type_string.startswith('sequence<') and type_string.endswith('>'):
        inner = type_string[len('sequence<'):-1]
        head, sep, bound = inner.rpartition(', ')
        if sep and bound.isdigit():
            return 'sequence', head, int(bound)
        return 'sequence', inner, None
    if type_string.endswith(']') and '[' in type_string:
        head, _, size = type_string[:-1].rpartition('[')
        if size.isdigit():
            return 'array', head, int(size)
    return '', type_string, None


def _type_name(element: str) -> str:
    """Name rosidl_runtime_py prints for an element type (``pkg/msg/Name`` for messages)."""
    if element.startswith('wstring'):
        return 'wstring'
    if element.startswith('string'):
        return 'string'
    if '/' in element:
        pkg, name = element.split('/', 1)
        return f'{pkg}/msg/{name}'
    return element


def _abbreviate_array_info(value, type_string: str) -> str:
    kind, element, size = _split_type(type_string)
    name = _type_name(element)
    if kind == 'array':
        return f'<array type: {name}[{size}]>'
    if kind == 'sequence' and size is not None:
        return f'<sequence type: {name}[{size}], length: {len(value)}>'
    if kind == 'sequence':
        return f'<sequence type: {name}, length: {len(value)}>'
    return 'unknown'


def _element_message_class(type_string: str):
    """Class of the elements of a sequence/array of messages, None for anything else."""
    kind, element, _ = _split_type(type_string)
    if kind and '/' in element:
        return get_message(element)
    return None


# --------------------------------------------------------------------------- to YAML


def message_to_yaml(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                    no_str: bool = False, flow_style: bool = False) -> str:
    """YAML text of ``msg`` as ``ros2 topic echo`` prints it (without the ``---``)."""
    return yaml.dump(
        message_to_ordereddict(msg, truncate_length=truncate_length, no_arr=no_arr,
                               no_str=no_str),
        Dumper=_Dumper, allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style)


def message_to_ordereddict(msg: Any, *, truncate_length: int | None = None,
                           no_arr: bool = False, no_str: bool = False) -> OrderedDict:
    """Field name -> converted value, in the order of the .msg file."""
    d = OrderedDict()
    for field_name, type_string in msg.get_fields_and_field_types().items():
        d[field_name] = _convert_value(
            getattr(msg, field_name, None), type_string=type_string,
            truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return d


def _convert_value(value, *, type_string: str | None = None, truncate_length=None,
                   no_arr=False, no_str=False):
    import numpy  # loaded by the message classes anyway; not by `ros2 run`

    kwargs = {'truncate_length': truncate_length, 'no_arr': no_arr, 'no_str': no_str}
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            value = ''.join([chr(c) for c in value[:truncate_length]]) + '...'
        else:
            value = ''.join([chr(c) for c in value])
    elif isinstance(value, str):
        if no_str is True:
            value = f'<string length: <{len(value)}>>'
        elif truncate_length is not None and len(value) > truncate_length:
            value = value[:truncate_length] + '...'
    elif isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        typename = tuple if isinstance(value, tuple) else list
        if no_arr is True and type_string is not None:
            value = _abbreviate_array_info(value, type_string)
        elif truncate_length is not None and len(value) > truncate_length:
            value = typename([_convert_value(v, **kwargs) for v in value[:truncate_length]]
                             + ['...'])
        else:
            value = typename([_convert_value(v, **kwargs) for v in value])
    elif isinstance(value, dict):
        value = {_convert_value(k): _convert_value(v, **kwargs) for k, v in value.items()}
    elif isinstance(value, numpy.number):
        value = value.item()
    elif not isinstance(value, (bool, float, int)):
        # neither a collection nor a primitive: a nested message
        value = message_to_ordereddict(value, **kwargs)
    return value


# --------------------------------------------------------------------------- from YAML


def set_message_fields(msg: Any, values: dict, expand_header_auto: bool = False,
                       expand_time_now: bool = False) -> list:
    """Set the fields of ``msg`` from ``values``; return the setters of ``auto``/``now`` stamps.

    Raises
    ------
    AttributeError
        ``values`` names a field ``msg`` does not have.
    TypeError
        A value does not fit its field.
    """
    import numpy

    timestamp_fields: list = []

    def set_fields(msg: Any, values: dict) -> None:
        try:
            items = values.items()
        except AttributeError:
            raise TypeError(
                f"Value '{values}' is expected to be a dictionary but is a "
                f'{type(values).__name__}') from None
        type_strings = msg.get_fields_and_field_types()
        for field_name, field_value in items:
            field = getattr(msg, field_name)
            field_type = type(field)
            qualified_class_name = f'{field_type.__module__}.{field_type.__name__}'
            if field_type is array.array:
                value = field_type(field.typecode, field_value)
            elif field_type is numpy.ndarray:
                value = numpy.array(field_value, dtype=field.dtype)
            elif type(field_value) is field_type:
                value = field_value
            elif qualified_class_name == 'std_msgs.msg._header.Header' and \
                    field_value == 'auto' and expand_header_auto:
                timestamp_fields.append(partial(setattr, field, 'stamp'))
                continue
            elif qualified_class_name == 'builtin_interfaces.msg._time.Time' and \
                    field_value == 'now' and expand_time_now:
                timestamp_fields.append(partial(setattr, msg, field_name))
                continue
            else:
                try:
                    value = field_type(field_value)
                except TypeError:
                    value = field_type()
                    set_fields(value, field_value)
            element_class = _element_message_class(type_strings[field_name])
            if element_class is not None:
                for n in range(len(value)):
                    submsg = element_class()
                    set_fields(submsg, value[n])
                    value[n] = submsg
            setattr(msg, field_name, value)

    set_fields(msg, values)
    return timestamp_fields
