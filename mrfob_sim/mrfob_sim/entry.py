"""Console entry points of the simulator's nodes (see :mod:`mrfob_control.ros.entry`)."""

from __future__ import annotations

from mrfob_control.ros.entry import launch

__all__ = ['actuator', 'arm', 'environment', 'outer_loop']


def actuator() -> None:
    """``ros2 run mrfob_sim actuator``."""
    launch('mrfob_sim.actuator_node')


def environment() -> None:
    """``ros2 run mrfob_sim environment``."""
    launch('mrfob_sim.environment_node')


def arm() -> None:
    """``ros2 run mrfob_sim arm``."""
    launch('mrfob_sim.arm_node')


def outer_loop() -> None:
    """``ros2 run mrfob_sim outer_loop``."""
    launch('mrfob_sim.outer_loop_node')
