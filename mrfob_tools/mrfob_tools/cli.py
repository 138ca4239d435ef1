"""What every mrfob_tools command shares: its parser, its error line, numbers and JSON.

- :class:`CommandParser`: an :class:`argparse.ArgumentParser` whose errors are one line
  ``<prog>: error: <message>`` on stderr with exit status 2 (no usage block), and whose help
  shows an option's default only where it is true and not already written by hand.
- :func:`report_error`: the same one line for an error found after parsing; the command
  returns the status it gets back.
- :func:`format_number`: a number for a table cell or a message, in the format of the call
  site; a missing value (None, NaN, inf) as ``-``.
- :func:`to_json`: JSON text of results holding numpy numbers, with NaN and inf as null (plain
  ``json.dumps`` writes them as ``NaN``/``Infinity``, which is not JSON).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import json
import math
import numbers
import sys

import numpy as np

__all__ = ['CommandParser', 'HelpFormatter', 'attempt', 'format_number', 'report_error',
           'to_json']


class HelpFormatter(argparse.HelpFormatter):
    """Append ``(default: X)`` to an option's help where X is a real default not yet stated.

    Left out: options without a default (None), flags (``store_true``, ``store_false``: their
    'default' is the value when absent, not a setting), required options, and help that
    already names its default (a hand-written 'default 0.14, Table I').
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ''
        if (action.default in (None, argparse.SUPPRESS) or action.nargs == 0
                or action.required or 'default' in text):
            return text
        return text + ' (default: %(default)s)'


class CommandParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line ``<prog>: error: <message>`` and exit status 2.

    ``error_prog`` names the command in that line when it differs from ``prog`` (a subcommand
    such as ``passivity map`` reports as ``passivity``).
    """

    def __init__(self, *args, error_prog: str | None = None, **kwargs) -> None:
        kwargs.setdefault('formatter_class', HelpFormatter)
        super().__init__(*args, **kwargs)
        self.error_prog = error_prog

    def error(self, message: str) -> None:
        """Print one line and exit with status 2 (argparse API: does not return)."""
        self.exit(2, f'{self.error_prog or self.prog}: error: {message}\n')


def report_error(prog: str, message: object, status: int) -> int:
    """Print ``<prog>: error: <message>`` on stderr; return ``status`` for the command to exit."""
    print(f'{prog}: error: {message}', file=sys.stderr)
    return status


def attempt(prog: str, work: Callable[[], object], errors: type[Exception] | tuple,
            status: int, writing: str | None = None) -> tuple[object, int]:
    """Run ``work()``; return (its result, 0), or (None, ``status``) after a one-line error.

    The errors a command expects (``errors``: bad input) and an OSError (a folder not
    writable, a disk full: ``writing`` names what was being written) are printed as
    ``<prog>: error: ...`` without a traceback.
    """
    try:
        return work(), 0
    except errors as exc:
        return None, report_error(prog, exc, status)
    except OSError as exc:
        what = f'cannot write {writing}: ' if writing else ''
        return None, report_error(prog, f'{what}{exc.strerror or exc}', status)


def format_number(value: object, spec: str = '.4g', *, missing: str | None = '-') -> str:
    """Return ``value`` formatted for a table or a message.

    A real number (int, float, numpy; not bool) is ``format(value, spec)``; None and a
    non-finite float are ``missing`` (with ``missing=None`` they are written like any other
    value: 'None', 'nan'); anything else, bool and text included, is ``str(value)``.
    """
    if missing is not None and (value is None or (
            isinstance(value, (float, np.floating)) and not math.isfinite(value))):
        return missing
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return format(value, spec)
    return str(value)


def _plain(obj: object) -> object:
    """``obj`` with numpy values as Python ones and non-finite floats as None (recursively)."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def to_json(obj: object, *, indent: int | None = 2) -> str:
    """Return ``obj`` as JSON text: numpy numbers as numbers, NaN and inf as null.

    Other values JSON cannot hold (a path, say) are written as their ``str``.
    """
    return json.dumps(_plain(obj), indent=indent, default=str, allow_nan=False)
