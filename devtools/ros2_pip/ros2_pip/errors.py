"""The errors the graph verbs raise: a sentence for the user, printed as it is."""

from __future__ import annotations

__all__ = ['GraphError', 'NodeNotFoundError']


class GraphError(RuntimeError):
    """A question to the graph or a service call failed; ``str()`` is the line to print.

    Raised in this process or in the daemon (which sends the sentence back); a verb that
    does not catch it ends with the sentence on stderr and exit status 1 (``ros2_pip.cli``).
    """


class NodeNotFoundError(GraphError):
    """The node a verb names is not in the graph: ros2cli's 'Node not found', exit status 1."""

    def __init__(self) -> None:
        super().__init__('Node not found')
