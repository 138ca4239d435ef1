"""Identification of an actuator (J_m and its friction) from recorded runs, ROS-free.

Public API: :func:`identify` / :func:`identify_bags` (the procedure, :mod:`.identify`),
:func:`write_outputs` (friction.yaml, report, figures), :class:`ExcitationParams` and
:func:`reference_table` (the protocol's excitation), :class:`IdentificationError`. The command
lines are ``identify`` (:mod:`.cli`) and ``experiment --protocol identification``
(:mod:`.protocol`, which alone needs ROS).
"""

from __future__ import annotations

from .errors import IdentificationError
from .excitation import COMPRESSED, ExcitationParams, reference_table
from .identify import Identification, identify, identify_bags
from .output import friction_parameters, write_outputs

__all__ = [
    'COMPRESSED',
    'ExcitationParams',
    'Identification',
    'IdentificationError',
    'friction_parameters',
    'identify',
    'identify_bags',
    'reference_table',
    'write_outputs',
]
