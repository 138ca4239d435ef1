"""ros2_pip: the ``ros2`` command (run, param, topic, node, lifecycle, bag) without ros2cli.

ROS 2 Jazzy from PyPI has no ros2cli; this package gives the same verbs, options, output and
exit statuses (the specification is docs/ros2_cli.md of the mrfob repository).
"""

from __future__ import annotations

__all__ = ['__version__']

__version__ = '0.2.0'
