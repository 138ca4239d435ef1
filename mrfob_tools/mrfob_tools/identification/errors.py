"""Errors of the identification: one class, a one-line message naming what is missing."""

from __future__ import annotations

__all__ = ['IdentificationError']


class IdentificationError(ValueError):
    """The data cannot identify the actuator (too short, no motion, saturated, bad input).

    ``str(err)`` is one line naming what is missing; the command line prints it and exits 2.
    """
