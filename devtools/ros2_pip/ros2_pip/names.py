"""Names in the ROS graph as users type them, and which of them are hidden."""

from __future__ import annotations

__all__ = ['absolute', 'full_name', 'is_hidden_name', 'is_hidden_node', 'split']

HIDDEN = '_'  # a name part starting with it is hidden from lists unless asked for


def absolute(name: str) -> str:
    """``name`` with a leading ``/`` (users may leave it out)."""
    return name if name.startswith('/') else '/' + name


def full_name(name: str, namespace: str) -> str:
    """``/ns/name`` from a base name and its namespace."""
    return namespace.rstrip('/') + '/' + name


def split(full: str) -> tuple[str, str]:
    """Split a node name into (base name, namespace), the namespace ``/`` at the root."""
    namespace, _, name = absolute(full).rpartition('/')
    return name, namespace or '/'


def is_hidden_node(full: str) -> bool:
    """Whether a node is hidden: its base name starts with ``_`` (as ros2cli decides)."""
    return split(full)[0].startswith(HIDDEN)


def is_hidden_name(name: str) -> bool:
    """Whether a topic or service name is hidden: any of its parts starts with ``_``."""
    return any(part.startswith(HIDDEN) for part in name.split('/'))
