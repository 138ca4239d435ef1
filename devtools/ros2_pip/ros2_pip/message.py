"""ROS messages as ``topic echo`` prints them (YAML, CSV) and filled from ``topic pub``'s YAML.

ros2cli does this with rosidl_runtime_py, which is not on PyPI; the same output is built here
from what every generated message class tells about itself, ``get_fields_and_field_types()``
(field name -> type string: ``double``, ``double[3]``, ``sequence<double, 5>``,
``string<=8``, ``std_msgs/Header``), in the order of the .msg file.

Printed values: a string or a byte sequence (as characters) longer than ``truncate_length``
is cut and ``...`` appended; so is an array (with a last element ``'...'``); ``no_arr``
prints ``<array type: double[3]>``, ``<sequence type: double[5], length: 2>`` or
``<sequence type: double, length: 2>`` instead of an array; ``no_str`` prints ``<string
length: <N>>``. ``tests/cli/test_message_yaml.py`` pins these texts.
"""

from __future__ import annotations

import array
import importlib
import sys
from collections import OrderedDict
import functools
from functools import partial
from typing import Any, NamedTuple

__all__ = ['NO_SUCH_MESSAGE', 'get_message', 'message_to_csv', 'message_to_yaml',
           'set_message_fields']

# What get_message raises for a name that is not a message's (see there).
NO_SUCH_MESSAGE = (ValueError, ModuleNotFoundError, AttributeError)


def get_message(identifier: str):
    """Return the message class called ``pkg/msg/Name`` (or ``pkg/Name``).

    Raises
    ------
    ValueError
        Not of that form, or not a message.
    ModuleNotFoundError, AttributeError
        No such package, no such message in it.
    """
    parts = identifier.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or '' in parts:
        raise ValueError(f"Expected the full name of an interface, got '{identifier}'")
    package, kind, name = parts
    cls = getattr(importlib.import_module(f'{package}.{kind}'), name)
    if not hasattr(cls, 'get_fields_and_field_types'):
        raise ValueError(f"Expected the full name of a message, got '{identifier}'")
    return cls


# --------------------------------------------------------------------------- field types


class FieldType(NamedTuple):
    """A field's type string taken apart: ``kind`` '' (single), 'array' or 'sequence'."""

    kind: str
    element: str
    size: int | None  # array size, sequence bound (None: unbounded)

    @classmethod
    def parse(cls, text: str) -> FieldType:
        """Take a type string apart: ``sequence<double, 5>`` -> ('sequence', 'double', 5)."""
        if text.startswith('sequence<') and text.endswith('>'):
            element, _, bound = text[len('sequence<'):-1].rpartition(', ')
            if element and bound.isdigit():
                return cls('sequence', element, int(bound))
            return cls('sequence', text[len('sequence<'):-1], None)
        head, bracket, size = text.rstrip(']').rpartition('[')
        if text.endswith(']') and bracket and size.isdigit():
            return cls('array', head, int(size))
        return cls('', text, None)

    def element_name(self) -> str:
        """Return the element type as ros2cli names it (no bounds; messages as pkg/msg/Name)."""
        for text in ('wstring', 'string'):
            if self.element.startswith(text):
                return text
        if '/' in self.element:
            package, name = self.element.split('/', 1)
            return f'{package}/msg/{name}'
        return self.element

    def abbreviated(self, value) -> str:
        """Return what ``--no-arr`` prints instead of an array or sequence."""
        if self.kind == 'array':
            return f'<array type: {self.element_name()}[{self.size}]>'
        bound = '' if self.size is None else f'[{self.size}]'
        return f'<sequence type: {self.element_name()}{bound}, length: {len(value)}>'

    def message_class(self):
        """Return the class of the elements when they are messages, else None."""
        return get_message(self.element) if self.kind and '/' in self.element else None


def _fields(msg) -> list[tuple[str, FieldType]]:
    return [(name, FieldType.parse(text))
            for name, text in msg.get_fields_and_field_types().items()]


def _is_array(value) -> bool:
    import numpy  # the message classes load it anyway

    return isinstance(value, (list, tuple, array.array, numpy.ndarray))


# --------------------------------------------------------------------------- to YAML


def _ordered_mapping(dumper, data: OrderedDict):
    import yaml

    pairs = [(dumper.represent_data(k), dumper.represent_data(v)) for k, v in data.items()]
    # no flow style on the mapping: --flow-style reaches only the sequences, as in ros2cli
    return yaml.nodes.MappingNode('tag:yaml.org,2002:map', pairs)


@functools.cache
def _dumper():
    """Return a YAML dumper that writes an OrderedDict as a plain mapping, keeping its order."""
    import yaml

    class Dumper(yaml.Dumper):
        pass

    Dumper.add_representer(OrderedDict, _ordered_mapping)
    return Dumper


class _Limits(NamedTuple):
    truncate_length: int | None
    no_arr: bool
    no_str: bool


def _plain(value, field: FieldType | None, limits: _Limits):
    """Return a field's value as YAML should print it."""
    import numpy

    cut = limits.truncate_length
    if isinstance(value, bytes):
        text = ''.join(chr(b) for b in value[:cut])
        return text + '...' if cut is not None and len(value) > cut else text
    if isinstance(value, str):
        if limits.no_str:
            return f'<string length: <{len(value)}>>'
        return value[:cut] + '...' if cut is not None and len(value) > cut else value
    if _is_array(value):
        if limits.no_arr and field is not None:
            return field.abbreviated(value)
        items = [_plain(v, None, limits) for v in value[:cut]]
        if cut is not None and len(value) > cut:
            items.append('...')
        return tuple(items) if isinstance(value, tuple) else items
    if isinstance(value, dict):
        return {_plain(k, None, limits): _plain(v, None, limits) for k, v in value.items()}
    if isinstance(value, numpy.number):
        return value.item()
    if isinstance(value, (bool, int, float)):
        return value
    return _as_dict(value, limits)  # a nested message


def _as_dict(msg, limits: _Limits) -> OrderedDict:
    return OrderedDict((name, _plain(getattr(msg, name), field, limits))
                       for name, field in _fields(msg))


def message_to_yaml(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                    no_str: bool = False, flow_style: bool = False) -> str:
    """Return the YAML ``ros2 topic echo`` prints for ``msg`` (without the ``---`` after it)."""
    import yaml

    tree = _as_dict(msg, _Limits(truncate_length, no_arr, no_str))
    return yaml.dump(tree, Dumper=_dumper(), allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style)


def message_to_csv(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                   no_str: bool = False) -> str:
    """One comma-separated line of every leaf field of ``msg`` (``topic echo --csv``)."""
    limits = _Limits(truncate_length, no_arr, no_str)

    def text(value, field: FieldType | None) -> str:
        if _is_array(value):
            if no_arr and field is not None:
                return field.abbreviated(value)
            parts = [text(v, None) for v in value[:truncate_length]]
            if truncate_length is not None and len(value) > truncate_length:
                parts.append('...')
            return ','.join(parts)
        if isinstance(value, str) and no_str:
            return f'<string length: <{len(value)}>>'
        if isinstance(value, (bytes, str)):
            if truncate_length is not None and len(value) > truncate_length:
                value = value[:truncate_length] + (b'...' if isinstance(value, bytes)
                                                   else '...')
            return str(value)
        if hasattr(value, 'get_fields_and_field_types'):
            return message_to_csv(value, **limits._asdict())
        return str(value)

    return ','.join(text(getattr(msg, name), field) for name, field in _fields(msg))


# --------------------------------------------------------------------------- from YAML


def set_message_fields(msg: Any, values: dict, expand_header_auto: bool = False,
                       expand_time_now: bool = False) -> list:
    """Fill ``msg`` from ``values`` (nested dicts and lists, as YAML loads them).

    With ``expand_header_auto`` a ``std_msgs/Header`` field given as ``auto``, and with
    ``expand_time_now`` a ``builtin_interfaces/Time`` field given as ``now``, are left to
    the caller: the returned list holds one function per such field that stores a stamp.

    Raises
    ------
    AttributeError
        ``values`` names a field the message does not have.
    TypeError
        A value does not fit its field.
    """
    import numpy

    stamps: list = []

    def fill(target, given) -> None:
        if not isinstance(given, dict):
            raise TypeError(f"Value '{given}' is expected to be a dictionary but is a "
                            f'{type(given).__name__}')
        types = dict(_fields(target))
        for name, value in given.items():
            current = getattr(target, name)
            kind = type(current)
            qualified = f'{kind.__module__}.{kind.__name__}'
            if qualified == 'std_msgs.msg._header.Header' and value == 'auto' \
                    and expand_header_auto:
                stamps.append(partial(setattr, current, 'stamp'))
                continue
            if qualified == 'builtin_interfaces.msg._time.Time' and value == 'now' \
                    and expand_time_now:
                stamps.append(partial(setattr, target, name))
                continue
            if kind is array.array:
                new = array.array(current.typecode, value)
            elif kind is numpy.ndarray:
                new = numpy.array(value, dtype=current.dtype)
            elif type(value) is kind:
                new = value
            else:
                try:
                    new = kind(value)
                except TypeError:  # a message given as a mapping
                    new = kind()
                    fill(new, value)
            element = types[name].message_class()
            if element is not None:
                new = [_filled(element, item, fill) for item in new]
            setattr(target, name, new)

    fill(msg, values)
    return stamps


def _filled(cls, given, fill):
    msg = cls()
    fill(msg, given)
    return msg
