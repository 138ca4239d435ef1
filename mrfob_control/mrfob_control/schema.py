"""Parameter schemas of the nodes, as data (no ROS import).

A node's parameters are declared once, as a :class:`Schema` of :class:`ParameterSpec`: name,
type, default, SI unit, rule (bounds or choices), read-only, description, and the core
dataclass field the value feeds. Everything else derives from it: the ROS declaration and
its descriptor (:mod:`mrfob_control.ros.parameters`), the validation of a change, the core
parameter objects (:func:`build`), the YAML presets and the parameter reference in
``docs/parameters.md`` (``ros2 run mrfob_tools presets``) and the fault suite's enumeration.

Where a parameter feeds a core field, its default, unit, rule and description come from that
field's metadata (:func:`mrfob_control.core.validation.quantity`) through :func:`from_field`;
a schema may only narrow the rule (e.g. a finite sanity bound for a node parameter).
Defaults come from the paper's Table I (:mod:`mrfob_control.core.table_i`).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
import dataclasses
from dataclasses import dataclass
import math
import re
import typing
from typing import Any

from mrfob_control.core.validation import Bounds, FINITE

__all__ = [
    'ENTRY_NAME',
    'SCHEDULING',
    'TOPIC_NAME',
    'TIMINGS',
    'TYPES',
    'ParameterSpec',
    'Schema',
    'build',
    'check_joint_names',
    'for_joints',
    'from_field',
    'joint_parameter',
    'joints_spec',
    'rate_spec',
    'spec',
    'timing_spec',
]

# Parameter types, named as ros2cli prints them.
TYPES = ('double', 'integer', 'string', 'bool', 'double_array', 'string_array', 'cpu_list')


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter: everything its declaration, validation and docs need."""

    name: str  # ROS parameter name, e.g. 'J_r' or 'model.f_m'
    type: str  # one of TYPES
    default: Any
    description: str  # what it is, the paper's symbol; the unit is added from ``unit``
    unit: str = ''  # SI unit ('-' dimensionless, '' for strings and flags)
    bounds: Bounds | None = None  # rule for numbers (doubles, integers, array entries)
    choices: tuple[str, ...] | None = None  # rule for strings
    read_only: bool = False  # fixed at start-up
    feeds: str | None = None  # core field fed, dotted for nested dataclasses ('pd.P')
    optional: bool = False  # NaN stands for "not given" (the value then comes from elsewhere)
    pattern: str | None = None  # rule for free-form strings: a regular expression ...
    pattern_doc: str = ''  # ... and what it means ('a topic name: ...')

    def __post_init__(self) -> None:
        """Check the spec itself (a wrong schema is a programming error)."""
        if self.type not in TYPES:
            msg = f'{self.name}: type {self.type!r} is not one of {TYPES}'
            raise ValueError(msg)
        if self.choices is not None and self.default not in self.choices:
            msg = f'{self.name}: default {self.default!r} is not one of {self.choices}'
            raise ValueError(msg)

    @property
    def rule(self) -> str:
        """The rule as one line: bounds, choices or nothing."""
        if self.choices is not None:
            return 'one of: ' + ', '.join(self.choices)
        if self.pattern is not None:
            return self.pattern_doc
        if self.bounds is not None:
            return self.bounds.describe(self.name)
        return ''

    @property
    def full_description(self) -> str:
        """Description with the unit, as the node's descriptor shows it."""
        unit = f' [{self.unit}]' if self.unit else ''
        return f'{self.description}{unit}'

    def check(self, value: Any) -> str | None:
        """Return why ``value`` breaks this parameter's rule, or None if it does not."""
        values = list(value) if self.type.endswith('_array') else [value]
        for v in values:
            if self.optional and isinstance(v, float) and math.isnan(v):
                continue
            if self.type in ('double', 'integer', 'double_array'):
                try:
                    (self.bounds or FINITE).check(self.name, v)
                except ValueError as exc:
                    return str(exc)
            if self.choices is not None and v not in self.choices:
                return f'{self.name} {v!r} is not one of {", ".join(self.choices)}'
            if self.pattern is not None and not re.fullmatch(self.pattern, str(v)):
                return f'{self.name} {v!r} is not {self.pattern_doc}'
        return None


def spec(name: str, type: str, default: Any, description: str, unit: str = '', *,
         gt: float | None = None, ge: float | None = None, lt: float | None = None,
         le: float | None = None, allow_inf: bool = False,
         choices: Iterable[str] | None = None, read_only: bool = False,
         feeds: str | None = None, pattern: tuple[str, str] | None = None) -> ParameterSpec:
    """Declare a parameter that feeds no core field (or states its own rule).

    ``pattern`` = (regular expression, what it means) rules a free-form string (names only:
    a topic, a JointState entry), which is never a path or a command.
    """
    bounds = None
    if any(b is not None for b in (gt, ge, lt, le)) or allow_inf:
        bounds = Bounds(lower=gt if gt is not None else ge, upper=lt if lt is not None else le,
                        lower_open=gt is not None, upper_open=lt is not None,
                        allow_inf=allow_inf)
    regex, doc = pattern if pattern is not None else (None, '')
    return ParameterSpec(name, type, default, description, unit, bounds,
                         None if choices is None else tuple(choices), read_only, feeds,
                         pattern=regex, pattern_doc=doc)


def _field(cls: type, path: str) -> dataclasses.Field:
    head, _, rest = path.partition('.')
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if head not in fields:
        msg = f'{cls.__name__} has no field {head!r}'
        raise ValueError(msg)
    if not rest:
        return fields[head]
    return _field(typing.get_type_hints(cls)[head], rest)


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()


def from_field(cls: type, path: str, *, name: str | None = None,
               description: str | None = None, ge: float | None = None,
               le: float | None = None, allow_inf: bool | None = None,
               read_only: bool = False, default: Any = None,
               optional: bool = False, feeds: bool = True) -> ParameterSpec:
    """Declare a parameter feeding field ``path`` of core dataclass ``cls`` (default, unit, rule).

    ``ge``/``le`` narrow the rule with finite bounds and ``allow_inf=False`` forbids the
    "no limit" value a core field may accept; ``default`` replaces the field's (the node's
    own choice, e.g. a finite torque limit where the core's default is none); ``optional``
    lets NaN stand for "not given"; ``feeds=False`` borrows the field's declaration for a
    parameter that the node turns into core objects itself.
    """
    f = _field(cls, path)
    meta = f.metadata
    if 'choices' in meta:
        return ParameterSpec(name or path, 'string', _default(f) if default is None else default,
                             description or meta['doc'], '', None, meta['choices'], read_only,
                             path if feeds else None)
    if 'bounds' not in meta:
        msg = f'{cls.__name__}.{path} declares no rule (use validation.quantity or choice)'
        raise ValueError(msg)
    b: Bounds = meta['bounds']
    if ge is not None and (b.lower is None or ge > b.lower):
        b = dataclasses.replace(b, lower=ge, lower_open=False)
    if le is not None and (b.upper is None or le < b.upper):
        b = dataclasses.replace(b, upper=le, upper_open=False)
    if allow_inf is not None:
        b = dataclasses.replace(b, allow_inf=allow_inf)
    value = _default(f) if default is None else default
    return ParameterSpec(name or path, 'double', float(value), description or meta['doc'],
                         meta['unit'], b, None, read_only, path if feeds else None, optional)


@dataclass(frozen=True)
class Schema:
    """The parameters of one node, in declaration order."""

    node: str  # node name
    parameters: tuple[ParameterSpec, ...]

    def __post_init__(self) -> None:
        """Check that names are unique."""
        names = [p.name for p in self.parameters]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            msg = f'schema {self.node}: duplicated parameter(s) {", ".join(dup)}'
            raise ValueError(msg)

    def __iter__(self) -> Iterator[ParameterSpec]:
        """Iterate over the parameter specs."""
        return iter(self.parameters)

    def __getitem__(self, name: str) -> ParameterSpec:
        """Return the spec named ``name`` (KeyError if none)."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def __contains__(self, name: object) -> bool:
        """Whether the schema declares ``name``."""
        return any(p.name == name for p in self.parameters)

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names in declaration order."""
        return tuple(p.name for p in self.parameters)

    def with_defaults(self, defaults: Mapping[str, Any]) -> Schema:
        """Return this schema with the defaults of ``defaults`` (name -> value) replaced.

        For a node that a container builds where another default fits better (the composed
        controller ticks on the plant's states); a value the user gives still wins.
        """
        for name, value in defaults.items():
            why = self[name].check(value)  # KeyError for a name the node lacks
            if why:
                raise ValueError(f'default {name} = {value!r}: {why}')
        return dataclasses.replace(self, parameters=tuple(
            dataclasses.replace(p, default=defaults[p.name]) if p.name in defaults else p
            for p in self.parameters))

    def feeding(self, prefix: str = '') -> tuple[ParameterSpec, ...]:
        """Specs that feed a core field (under ``prefix``, e.g. ``'pd.'``)."""
        return tuple(p for p in self.parameters if p.feeds and p.feeds.startswith(prefix))


def build(cls: type, schema: Schema, values: Mapping[str, Any]) -> Any:
    """Build core dataclass ``cls`` from parameter ``values`` through the specs' ``feeds``.

    Nested dataclass fields (``pd.P``) are built recursively; fields no parameter feeds keep
    their defaults. The dataclass validates itself (ValueError naming the rule).
    """
    kwargs: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for p in schema.feeding():
        if p.name not in values:
            continue
        head, _, rest = p.feeds.partition('.')
        if rest:
            nested.setdefault(head, {})[rest] = values[p.name]
        else:
            kwargs[head] = values[p.name]
    hints = typing.get_type_hints(cls)
    for head, sub in nested.items():
        kwargs[head] = hints[head](**sub)
    return cls(**kwargs)


# --------------------------------------------------------------------------------------------
# Parameters every node has
# --------------------------------------------------------------------------------------------
TIMINGS = ('realtime', 'lockstep')  # see mrfob_control.ros.timing
TOPIC_NAME = (r'[~/]?[A-Za-z_][A-Za-z0-9_/]*', "a topic name: letters, digits, '_' and '/'")
ENTRY_NAME = (r'[A-Za-z0-9_./-]*', "a JointState entry name: letters, digits, '_', '.', '/' "
              "and '-'")


def timing_spec(description: str) -> ParameterSpec:
    """Declare ``timing``: realtime (wall-clock timers) or lockstep (simulation time)."""
    return spec('timing', 'string', 'realtime', description, choices=TIMINGS, read_only=True)


def rate_spec(default: float, description: str, read_only: bool = True) -> ParameterSpec:
    """Declare ``rate_hz``: the node's loop rate [Hz] in [1, 1e5]."""
    return spec('rate_hz', 'double', default, description, 'Hz', ge=1.0, le=1e5,
                read_only=read_only)


SCHEDULING = (
    spec('sched_priority', 'integer', 0, 'SCHED_FIFO priority of this process (all its '
         'threads) [1..99]; 0 = leave the default scheduler; needs root or CAP_SYS_NICE',
         ge=0, le=99, read_only=True),
    # Default '' (any CPU): rclpy cannot declare an empty integer array, and an unset
    # parameter breaks the node's get_parameters service (ros2 param dump). Dynamic typing so
    # that `-p cpu_affinity:=1` (YAML integer) and `:=[0, 1]` work as well as `:="'0,2-3'"`.
    spec('cpu_affinity', 'cpu_list', '', "CPUs this process (all its threads) may run on, as "
         "taskset -c takes them ('1', '0,2-3'); '' = any", read_only=True),
)



# --------------------------------------------------------------------------------------------
# Joints
# --------------------------------------------------------------------------------------------
_JOINT_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')


def joints_spec(description: str) -> ParameterSpec:
    """Declare ``joints``: the joint names, in the order of every per-joint array."""
    return spec('joints', 'string_array', ['joint1'], description, read_only=True)


def check_joint_names(joints, reserved: Iterable[str] = ()) -> list[str]:
    """Return ``joints`` as a list if they are usable names, else raise ValueError naming one.

    A name must start with a letter and hold letters, digits and '_' only (it prefixes
    parameter and topic names), must be unique and must not be a node-level parameter.
    """
    names = [str(j) for j in joints]
    if not names:
        msg = 'joints is empty: name at least one joint'
        raise ValueError(msg)
    reserved = set(reserved)
    for j in names:
        if not _JOINT_NAME.match(j):
            msg = (f'joints: {j!r} is not a usable joint name (a letter, then letters, '
                   "digits or '_')")
            raise ValueError(msg)
        if j in reserved:
            msg = f'joints: {j!r} is also a parameter of this node; rename the joint'
            raise ValueError(msg)
    dup = sorted({j for j in names if names.count(j) > 1})
    if dup:
        msg = f'joints: {", ".join(dup)} given more than once'
        raise ValueError(msg)
    return names


def joint_parameter(joints, joint: str, name: str) -> str:
    """Return the name of ``joint``'s parameter ``name``: plain for one joint, else prefixed.

    The ros2_controllers habit (``joint2.J_r``) for several joints, while a single-joint node
    keeps the plain names (``J_r``).
    """
    return name if len(joints) == 1 else f'{joint}.{name}'


def for_joints(node: str, node_specs: Iterable[ParameterSpec],
               joint_specs: Iterable[ParameterSpec], joints) -> Schema:
    """Return a node's schema: its own parameters, then every joint's (:func:`joint_parameter`)."""
    joint_specs = tuple(joint_specs)
    specs = list(node_specs)
    for j in joints:
        specs += [dataclasses.replace(p, name=joint_parameter(joints, j, p.name))
                  for p in joint_specs]
    return Schema(node, tuple(specs))
