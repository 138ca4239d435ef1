"""Fig. 7's protocol compressed in time, so that lockstep tests through the nodes take seconds."""

from __future__ import annotations

import dataclasses

from mrfob_control.core.reference import ReferenceProfile
from mrfob_sim.core.environment import EnvironmentSchedule
from mrfob_tools.offline.scenario import load_scenario


def compressed_fig7(duration: float, switch_at: float, frequency: float,
                    amplitude: float = 0.2):
    """Return Fig. 7 shortened to ``duration`` [s], with the nodes' split coupling.

    Soft -> stiff environment at ``switch_at`` [s]; square wave of ``amplitude`` [N m] about
    0.6 N m at ``frequency`` [Hz].
    """
    sc = load_scenario('fig7')
    plant = dataclasses.replace(
        sc.plant, duration=duration, coupling='split_extrapolate',
        environment=EnvironmentSchedule((0.0, switch_at), sc.plant.environment.params))
    reference = ReferenceProfile(kind='square', offset=0.6, amplitude=amplitude,
                                 frequency=frequency)
    return dataclasses.replace(sc, plant=plant, reference=reference)
