"""ros2_pip: ``ros2 run|param|topic|node|lifecycle|bag`` for ROS 2 Jazzy from PyPI (no ros2cli)."""

from __future__ import annotations

__all__ = ['__version__']

__version__ = '0.1.0'
