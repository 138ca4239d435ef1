"""Offline (ROS-free) closed-loop simulation and the paper's scenarios."""

from __future__ import annotations

from mrfob_tools.offline.runner import OfflineResult, PlantSetup, simulate, simulate_batch

__all__ = ['OfflineResult', 'PlantSetup', 'simulate', 'simulate_batch']
