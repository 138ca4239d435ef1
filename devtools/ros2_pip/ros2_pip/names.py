"""Names in the ROS graph as users type them, and which of them are hidden."""

from __future__ import annotations

from typing import NamedTuple

__all__ = ['NodeName', 'absolute', 'full_name', 'is_hidden_name', 'is_hidden_node', 'split']

HIDDEN = '_'  # a name part starting with it is hidden from lists unless asked for


class NodeName(NamedTuple):
    """A node's base name and namespace (``'/'`` at the root)."""

    name: str
    namespace: str

    @property
    def full(self) -> str:
        """The fully qualified name, ``/ns/name``."""
        return full_name(self.name, self.namespace)


def absolute(name: str) -> str:
    """``name`` with a leading ``/`` (users may leave it out)."""
    return name if name.startswith('/') else '/' + name


def full_name(name: str, namespace: str) -> str:
    """``/ns/name`` from a base name and its namespace."""
    return namespace.rstrip('/') + '/' + name


def split(full: str) -> NodeName:
    """Split a node name into base name and namespace (made absolute first)."""
    namespace, _, name = absolute(full).rpartition('/')
    return NodeName(name, namespace or '/')


def is_hidden_node(full: str) -> bool:
    """Whether a node is hidden: its base name starts with ``_`` (as ros2cli decides)."""
    return split(full).name.startswith(HIDDEN)


def is_hidden_name(name: str) -> bool:
    """Whether a topic or service name is hidden: any of its parts starts with ``_``."""
    return any(part.startswith(HIDDEN) for part in name.split('/'))
