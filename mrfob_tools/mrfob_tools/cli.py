"""What every mrfob_tools command shares: its parser and its error line.

- :class:`CommandParser`: an :class:`argparse.ArgumentParser` whose errors are one line
  ``<prog>: error: <message>`` on stderr with exit status 2 (no usage block), and whose help
  shows an option's default only where it is true and not already written by hand.
- :func:`report_error`: the same one line for an error found after parsing; the command
  returns the status it gets back.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ['CommandParser', 'HelpFormatter', 'report_error']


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
