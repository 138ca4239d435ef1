"""Declaring and validating a node's parameters from its schema (:mod:`mrfob_control.schema`).

:func:`declare` declares every parameter of a :class:`~mrfob_control.schema.Schema` with a
descriptor built from its spec (description with the unit; a ``FloatingPointRange`` /
``IntegerRange`` where the rule is a closed interval, which rclpy then enforces with its own
reason; otherwise the rule as ``additional_constraints``, e.g. ``0 < J_r <= 1e+06`` for an open
bound, which :func:`reason` enforces), checks the start-up values against the rules and returns
them. :func:`add_named_validator` registers a node's on-set callback so that every rejection
names the parameter.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
import difflib
import sys
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, ParameterNotDeclaredException
from rclpy.node import Node
from rclpy.parameter import Parameter
import yaml

from mrfob_control.schema import ParameterSpec, Schema

__all__ = [
    'UnknownParameterError',
    'add_input_checks',
    'add_named_validator',
    'declare',
    'descriptor',
    'reason',
    'rejected',
    'warn_unknown',
]

_ROS_TYPES = {
    'double': ParameterType.PARAMETER_DOUBLE,
    'integer': ParameterType.PARAMETER_INTEGER,
    'string': ParameterType.PARAMETER_STRING,
    'bool': ParameterType.PARAMETER_BOOL,
    'double_array': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'string_array': ParameterType.PARAMETER_STRING_ARRAY,
    'cpu_list': ParameterType.PARAMETER_STRING,
}
_UNSET = {'double_array': Parameter.Type.DOUBLE_ARRAY,
          'string_array': Parameter.Type.STRING_ARRAY}
# cpu_list: a string, or what YAML makes of `1` and `[0, 1]` (dynamic typing).
_CPU_LIST_RULE = "CPU list: numbers, ',' and '-' (as taskset -c)"
_INTEGERS_OK = 'an integer is taken as this double'  # see add_input_checks


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Return the ROS descriptor of ``spec``: type, description with unit, range or rule."""
    d = ParameterDescriptor(type=_ROS_TYPES[spec.type], description=spec.full_description,
                            read_only=spec.read_only)
    b = spec.bounds
    if spec.type == 'cpu_list':
        d.dynamic_typing = True
        d.additional_constraints = _CPU_LIST_RULE
    elif spec.type == 'double' and b is not None and b.closed:
        d.floating_point_range = [FloatingPointRange(from_value=float(b.lower),
                                                     to_value=float(b.upper), step=0.0)]
        d.additional_constraints = _INTEGERS_OK
    elif spec.type == 'integer' and b is not None and b.closed:
        d.integer_range = [IntegerRange(from_value=int(b.lower), to_value=int(b.upper),
                                        step=1)]
    elif spec.rule:
        d.additional_constraints = spec.rule
        if spec.type == 'double':
            d.additional_constraints += '; ' + _INTEGERS_OK
    return d


def declare(node: Node, schema: Schema) -> dict[str, Any]:
    """Declare every parameter of ``schema`` on ``node``; return the start-up values.

    Start-up values come from the command line (``-p name:=value``) and params files. An
    integer given for a double (``-p omega_q:=20``, as users type it) is taken as that double;
    a value of another wrong type, or one that breaks its rule, raises ValueError with one
    line naming the parameter, so that the node does not start (``run_node`` prints it). A
    name the node does not have is reported in one warning with the closest known name
    (:func:`warn_unknown`). Also registers :func:`add_input_checks` for later changes.
    """
    overrides = node._parameter_overrides  # rclpy keeps the start-up values here
    values = {}
    for spec in schema:
        name = spec.name
        if node.has_parameter(name):  # declared ahead (joints: the schema depends on it)
            values[name] = node.get_parameter(name).value
            continue
        given = overrides.get(name)
        if given is not None and spec.type == 'double' and \
                given.type_ == Parameter.Type.INTEGER:
            overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(given.value))
        default = _UNSET.get(spec.type) if spec.default is None else spec.default
        try:
            values[name] = node.declare_parameter(name, default, descriptor(spec)).value
        except InvalidParameterTypeException:
            value = overrides[name].value
            msg = (f'{name} = {value!r} is a {_type_name(value)}, but {name} is a '
                   f'{spec.type.replace("_", " ")}')
            raise ValueError(msg) from None
        why = spec.check(values[name]) if values[name] is not None else None
        if why:
            raise ValueError(why)
    warn_unknown(node)
    add_input_checks(node, schema)
    return values


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return 'list'
    return {int: 'integer', float: 'double', str: 'string'}.get(type(value), type(value).__name__)


def _closest(name: str, known: Iterable[str]) -> str:
    """' (did you mean X?)' for the closest known name, '' if none is close."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6) or \
        difflib.get_close_matches(name.lower(), [k.lower() for k in known], n=1, cutoff=0.6)
    if not match:
        return ''
    hit = next((k for k in known if k == match[0] or k.lower() == match[0]), match[0])
    return f' (did you mean {hit}?)'


def _wildcard_keys(argv: Sequence[str]) -> set[str]:
    """Keys that params files give every node (``/**`` sections): not this node's to judge."""
    keys: set[str] = set()
    files = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == '--params-file']
    for path in files:
        try:
            with open(path, encoding='utf-8') as f:
                data = yaml.safe_load(f) or {}
        except (OSError, yaml.YAMLError):
            continue  # rcl has read the file already; whatever it objected to, it said
        for section, body in data.items() if isinstance(data, dict) else ():
            if '*' in str(section) and isinstance(body, dict):
                keys.update((body.get('ros__parameters') or {}).keys())
    return keys


def warn_unknown(node: Node, argv: Sequence[str] | None = None) -> None:
    """Warn once per start-up value whose name ``node`` does not declare.

    A misspelt ``-p Jr:=0.2`` or params-file key would otherwise be ignored silently and the
    default run. Keys of a ``/**`` section of a params file are meant for every node, so the
    ones this node does not have are skipped (a ROS user shares such a file between nodes).
    """
    shared = _wildcard_keys(sys.argv if argv is None else argv)
    known = list(node._parameters)
    for name in sorted(set(node._parameter_overrides) - set(known)):
        if name in shared:
            continue
        node.get_logger().warn(f'unknown parameter {name!r} given at start-up, ignored'
                               f'{_closest(name, known)}')


class UnknownParameterError(ParameterNotDeclaredException):
    """A change names a parameter the node does not have (rclpy's text names none)."""

    def __init__(self, name: str, node: Node) -> None:
        super().__init__([name])
        self._text = (f'{name} is not a parameter of {node.get_fully_qualified_name()}'
                      f'{_closest(name, list(node._parameters))}')

    def __str__(self) -> str:
        """Return the one-line reason the parameter service answers with."""
        return self._text


def add_input_checks(node: Node, schema: Schema) -> None:
    """Before rclpy's own checks: take an integer for a double, name an unknown parameter.

    ``ros2 param set /controller omega_q 20`` types 20 as an integer; it is set as 20.0.
    ``ros2 param set /controller J_R 1.0`` is refused with 'J_R is not a parameter of
    /controller (did you mean J_r?)' instead of rclpy's 'Invalid access to undeclared
    parameter(s): []' (its generator is consumed before it is listed).
    """
    def pre_set(parameters: list[Parameter]) -> list[Parameter]:
        out = []
        for p in parameters:
            if not node.has_parameter(p.name):
                raise UnknownParameterError(p.name, node)
            if p.name in schema and schema[p.name].type == 'double' and \
                    p.type_ == Parameter.Type.INTEGER:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    node.add_pre_set_parameters_callback(pre_set)


def reason(schema: Schema, parameters: Sequence[Parameter]) -> str | None:
    """Why a change breaks a declared rule (the first one found), or None."""
    for p in parameters:
        if p.name in schema and p.value is not None:
            why = schema[p.name].check(p.value)
            if why:
                return why
    return None


def rejected(why: str | None) -> SetParametersResult:
    """Return a SetParametersResult refusing with ``why`` (accepting when None)."""
    if why is None:
        return SetParametersResult(successful=True)
    return SetParametersResult(successful=False, reason=why)


def _named(result: SetParametersResult, names: Sequence[str]) -> SetParametersResult:
    if not result.successful and not any(n in result.reason for n in names):
        result.reason = f'{", ".join(names)}: {result.reason}'
    return result


def add_named_validator(node: Node, validate: Callable) -> None:
    """Register ``validate`` as the on-set callback; its rejection reasons name the parameter.

    A core dataclass may name its field rather than the parameter (``compensation`` for
    ``mode``), so the names of the parameters being set are prefixed where the reason lacks
    them. rclpy's own checks before this callback (range, read-only) name the parameter,
    except the type check ("Wrong parameter type, expected 'Type.DOUBLE' got 'Type.STRING'"),
    whose text ros2cli prints as it is; it is left as rclpy words it.
    """
    node.add_on_set_parameters_callback(
        lambda parameters: _named(validate(parameters), [p.name for p in parameters]))
