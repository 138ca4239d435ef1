"""Validation rules of the core parameter dataclasses, declared once per field.

A rule is a :class:`Bounds` (lower and upper bound, each open or closed, optionally allowing
+inf as "no limit") or a set of choices. A dataclass field carries its default, SI unit, rule
and description as metadata (:func:`quantity`, :func:`choice`); the class validates itself in
``__post_init__`` with :func:`validate_fields`, and the ROS parameter schemas take the same
default, unit and rule from the field (``mrfob_control.schema.from_field``), so a rule is
written in exactly one place.

Every check raises :class:`ValueError` with a message naming the field, its value and the rule
broken, so that a ROS wrapper can pass it on as the reason for a rejected parameter change.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
import dataclasses
from dataclasses import dataclass
import math
from typing import Any

__all__ = [
    'FINITE',
    'NONNEGATIVE',
    'POSITIVE',
    'POSITIVE_OR_INF',
    'Bounds',
    'choice',
    'quantity',
    'require_entries',
    'require_finite',
    'require_nonnegative',
    'require_positive',
    'require_positive_or_inf',
    'validate_fields',
]


def _as_float(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        msg = f'{name} must be a number, got {value!r}'
        raise ValueError(msg)
    return float(value)


def _num(x: float) -> str:
    return f'{x:g}'


@dataclass(frozen=True)
class Bounds:
    """A numeric rule: ``lower <(=) value <(=) upper``; None leaves a side unbounded.

    ``allow_inf`` accepts +inf as "no limit" (torque limits, filter cut-offs) whatever the
    upper bound; NaN and -inf are always refused.
    """

    lower: float | None = None
    upper: float | None = None
    lower_open: bool = False  # True: value > lower; False: value >= lower
    upper_open: bool = False  # True: value < upper; False: value <= upper
    allow_inf: bool = False

    def check(self, name: str, value: object) -> float:
        """Return ``value`` as float if it satisfies the rule, else raise ValueError."""
        v = _as_float(name, value)
        if self.allow_inf and v == math.inf:
            return v
        if not math.isfinite(v):
            if self.allow_inf and self.lower is not None:
                msg = f'{name} = {v} must be {self._lower_text()} (inf for no limit)'
            else:
                msg = f'{name} = {v} must be finite'
            raise ValueError(msg)
        if self.lower is not None and (v <= self.lower if self.lower_open else v < self.lower):
            inf = ' (inf for no limit)' if self.allow_inf else ''
            msg = f'{name} = {v} must be {self._lower_text()}{inf}'
            raise ValueError(msg)
        if self.upper is not None and (v >= self.upper if self.upper_open else v > self.upper):
            msg = f'{name} = {v} must be {"<" if self.upper_open else "<="} {_num(self.upper)}'
            raise ValueError(msg)
        return v

    def _lower_text(self) -> str:
        return f'{">" if self.lower_open else ">="} {_num(self.lower)}'

    @property
    def closed(self) -> bool:
        """Both sides bounded and closed (what a ROS FloatingPointRange can state exactly)."""
        return (self.lower is not None and self.upper is not None and not self.lower_open
                and not self.upper_open and not self.allow_inf)

    def describe(self, name: str) -> str:
        """Return the rule as text, e.g. ``0 < J_r <= 1e+06`` or ``omega_d > 0 (inf: none)``."""
        left = '' if self.lower is None else \
            f'{_num(self.lower)} {"<" if self.lower_open else "<="} '
        right = '' if self.upper is None else \
            f' {"<" if self.upper_open else "<="} {_num(self.upper)}'
        text = f'{left}{name}{right}' if (left or right) else f'{name} finite'
        return text + (' (inf: no limit)' if self.allow_inf else '')


POSITIVE = Bounds(lower=0.0, lower_open=True)
NONNEGATIVE = Bounds(lower=0.0)
FINITE = Bounds()
POSITIVE_OR_INF = Bounds(lower=0.0, lower_open=True, allow_inf=True)


def require_finite(name: str, value: object) -> float:
    """Return ``value`` as float if it is a finite number, else raise ValueError."""
    return FINITE.check(name, value)


def require_positive(name: str, value: object) -> float:
    """Return ``value`` as float if it is finite and > 0, else raise ValueError."""
    return POSITIVE.check(name, value)


def require_nonnegative(name: str, value: object) -> float:
    """Return ``value`` as float if it is finite and >= 0, else raise ValueError."""
    return NONNEGATIVE.check(name, value)


def require_positive_or_inf(name: str, value: object) -> float:
    """Return ``value`` as float if it is > 0 (``inf`` allowed, meaning no limit), else raise."""
    return POSITIVE_OR_INF.check(name, value)


def require_entries(name: str, items: Iterable[object], types: type | tuple[type, ...],
                    what: str | None = None) -> None:
    """Raise ValueError if an entry of ``items`` is not an instance of ``types``.

    The message reads ``{name} entries must be {what}, got {entry!r}``; ``what`` defaults to
    the class name(s) of ``types``.
    """
    if what is None:
        what = ' or '.join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
    for item in items:
        if not isinstance(item, types):
            msg = f'{name} entries must be {what}, got {item!r}'
            raise ValueError(msg)


def quantity(default: float | None, unit: str, doc: str, *, gt: float | None = None,
             ge: float | None = None, lt: float | None = None, le: float | None = None,
             allow_inf: bool = False) -> Any:
    """Return a dataclass field holding a number in ``unit``, ruled by gt/ge/lt/le.

    ``default`` may be ``dataclasses.MISSING`` (a required field) or None (an optional one,
    left unchecked while None).
    """
    if gt is not None and ge is not None or lt is not None and le is not None:
        msg = 'give gt or ge, and lt or le, not both'
        raise ValueError(msg)
    bounds = Bounds(lower=gt if gt is not None else ge, upper=lt if lt is not None else le,
                    lower_open=gt is not None, upper_open=lt is not None, allow_inf=allow_inf)
    return dataclasses.field(default=default,
                             metadata={'unit': unit, 'doc': doc, 'bounds': bounds})


def choice(default: str, choices: Sequence[str], doc: str) -> Any:
    """Return a dataclass field holding one of ``choices``."""
    return dataclasses.field(default=default,
                             metadata={'unit': '', 'doc': doc, 'choices': tuple(choices)})


def validate_fields(obj: object) -> None:
    """Check every field of dataclass ``obj`` declared with :func:`quantity` or :func:`choice`.

    Numbers are stored back as float (an int given for a double is accepted, as users type
    it). Raises ValueError naming the first field that breaks its rule.
    """
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None and f.default is None:
            continue  # an optional field left out
        if 'bounds' in f.metadata:
            object.__setattr__(obj, f.name, f.metadata['bounds'].check(f.name, value))
        elif 'choices' in f.metadata and value not in f.metadata['choices']:
            msg = f'{f.name} {value!r} is not one of {", ".join(f.metadata["choices"])}'
            raise ValueError(msg)
