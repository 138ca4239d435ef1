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
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from mrfob_control.schema import ParameterSpec, Schema

__all__ = ['add_named_validator', 'declare', 'descriptor', 'reason', 'rejected']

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
    elif spec.type == 'integer' and b is not None and b.closed:
        d.integer_range = [IntegerRange(from_value=int(b.lower), to_value=int(b.upper),
                                        step=1)]
    elif spec.rule:
        d.additional_constraints = spec.rule
    return d


def declare(node: Node, schema: Schema, names: Iterable[str] | None = None) -> dict[str, Any]:
    """Declare the parameters of ``schema`` (or only ``names``) on ``node``; return the values.

    A start-up value (command line, params file) that breaks its rule raises ValueError with
    the rule, so that the node does not start (``run_node`` prints it as one line).
    """
    wanted = schema.names if names is None else tuple(names)
    values = {}
    for name in wanted:
        spec = schema[name]
        default = _UNSET.get(spec.type) if spec.default is None else spec.default
        values[name] = node.declare_parameter(name, default, descriptor(spec)).value
        why = spec.check(values[name]) if values[name] is not None else None
        if why:
            raise ValueError(why)
    return values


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
