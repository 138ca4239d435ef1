"""Console entry points of the simulator's nodes (see :mod:`mrfob_control.ros.entry`)."""

from __future__ import annotations

from mrfob_control.ros.entry import launch

__all__ = ['actuator', 'environment']


def actuator() -> None:
    """``ros2 run mrfob_sim actuator``."""
    launch('mrfob_sim.actuator_node')


def environment() -> None:
    """``ros2 run mrfob_sim environment``."""
    launch('mrfob_sim.environment_node')
