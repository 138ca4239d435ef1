"""Small validators shared by the core parameter dataclasses.

Each raises :class:`ValueError` with a message naming the field, its value and the rule broken,
so that a ROS wrapper can pass the message on as the reason for a rejected parameter change.
"""

from __future__ import annotations

import math

__all__ = ['require_finite', 'require_nonnegative', 'require_positive', 'require_positive_or_inf']


def _as_float(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        msg = f'{name} must be a number, got {value!r}'
        raise ValueError(msg)
    return float(value)


def require_finite(name: str, value: object) -> float:
    """Return ``value`` as float if it is a finite number, else raise ValueError."""
    v = _as_float(name, value)
    if not math.isfinite(v):
        msg = f'{name} = {v} must be finite'
        raise ValueError(msg)
    return v


def require_positive(name: str, value: object) -> float:
    """Return ``value`` as float if it is finite and > 0, else raise ValueError."""
    v = require_finite(name, value)
    if v <= 0.0:
        msg = f'{name} = {v} must be > 0'
        raise ValueError(msg)
    return v


def require_nonnegative(name: str, value: object) -> float:
    """Return ``value`` as float if it is finite and >= 0, else raise ValueError."""
    v = require_finite(name, value)
    if v < 0.0:
        msg = f'{name} = {v} must be >= 0'
        raise ValueError(msg)
    return v


def require_positive_or_inf(name: str, value: object) -> float:
    """Return ``value`` as float if it is > 0 (``inf`` allowed, meaning no limit), else raise."""
    v = _as_float(name, value)
    if math.isnan(v) or v <= 0.0:
        msg = f'{name} = {v} must be > 0 (inf for no limit)'
        raise ValueError(msg)
    return v
