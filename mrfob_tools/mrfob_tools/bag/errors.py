"""Errors of the bag tools: one class per kind of failure, each with a one-line message."""

from __future__ import annotations

__all__ = ['BagError', 'BagExistsError', 'BagReadError', 'BagWriteError', 'DecodeError',
           'NoDataError']


class BagError(Exception):
    """Base of every bag error; ``str(err)`` is a one-line message naming the path."""


class BagWriteError(BagError):
    """A bag cannot be created or written (exists already, bad option, closed)."""


class BagExistsError(BagWriteError):
    """The bag directory exists and overwriting was not asked for; ``path`` names it.

    A command that offers overwriting catches this one to name its own flag (``record``:
    ``--overwrite``).
    """

    def __init__(self, message: str, path) -> None:
        super().__init__(message)
        self.path = path


class BagReadError(BagError):
    """A path is not a readable bag (missing, empty, truncated, not a rosbag2 directory)."""


class NoDataError(BagError):
    """A readable bag lacks the topics or fields an analysis needs."""


class DecodeError(BagError):
    """Serialized messages do not match the fixed layout of their definition."""
