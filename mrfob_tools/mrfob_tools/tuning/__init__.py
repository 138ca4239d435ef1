"""Tuning J_r, f_r, omega_q of the MR-FOB for an identified actuator (ROS-free).

:func:`build_problem` (inputs), :func:`tune` (passivity filter, sweep, choice),
:func:`write_outputs` (controller.yaml, report, figure); the command line is ``tune``
(:mod:`.cli`).
"""

from __future__ import annotations

from .output import controller_parameters, write_outputs
from .problem import build_problem, SweepGrid, TuneError, TuneProblem
from .tune import tune, TuneResult

__all__ = ['SweepGrid', 'TuneError', 'TuneProblem', 'TuneResult', 'build_problem',
           'controller_parameters', 'tune', 'write_outputs']
