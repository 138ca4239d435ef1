"""The sampled loop a stability study models, run in the time domain with the project's kernels.

:func:`run_sampled_loop` closes :class:`~mrfob_control.core.compensation.ForceController`
(``controller_step``, the kernel of the nodes and of the offline runner) on the simulator's
RK4 actuator (:class:`~mrfob_sim.core.plant.ActuatorSim`) with the timing a
:class:`~mrfob_control.core.passivity.LoopTiming` describes: each command is applied
``delay`` ticks after the measurement it was computed from, the observer integrates its own
command or the applied one, theta' is given or estimated. The link side is held at
q = q_dot = 0, so tau_e = k theta: the locked end, or the free end as a spring of
:data:`FREE_END_K`. Unlike the offline runner it refuses no unstable set and has no
environment model: it is the loop of :func:`~mrfob_control.core.passivity.loop_poles` and
nothing more, whose growth rate ``tests/control/test_loop_stability.py`` compares with the
poles' and ``benchmarks/loop_stability.py`` prints beside them.
"""

from __future__ import annotations

from collections import deque
from dataclasses import replace

import numpy as np

from mrfob_control.core.compensation import ControllerParams, ForceController
from mrfob_control.core.passivity import LoopTiming
from mrfob_control.core.velocity import VelocityParams
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.plant import ActuatorSim

__all__ = ['FREE_END_K', 'run_sampled_loop']

# [N m/rad] a spring this soft carries no torque over a run (tau_e < 1e-9 theta): the free end.
FREE_END_K = 1e-9


def run_sampled_loop(controller: ControllerParams, timing: LoopTiming, J_m: float, k: float,
                     n: int, theta_dot_0: float = 1.0, substeps: int = 20) -> np.ndarray:
    """Return the commands tau_m[i] [N m] of n ticks from theta = 0, theta_dot = theta_dot_0.

    tau_ref = 0 throughout; J_m [kg m^2] and k [N m/rad] are the actuator's, integrated by RK4
    in ``substeps`` steps per period. The controller's velocity source (and omega_v) are the
    timing's, so that the run is the loop the timing's model describes.
    """
    T = timing.period
    sim = ActuatorSim(ActuatorParams(J_m=J_m, k=k), h=T / substeps)
    sim.x[1] = theta_dot_0
    ctl = ForceController(replace(controller, velocity=timing.velocity,
                                  velocity_params=VelocityParams(omega_v=timing.omega_v)))
    queue = deque([0.0] * timing.delay)  # commands computed, not yet applied
    on_applied = timing.observer_torque == 'applied'
    applied = 0.0
    out = np.empty(n)
    for i in range(n):
        theta, theta_dot = sim.x[0], sim.x[1]
        # At the first tick no torque has been applied yet: the observer takes its command.
        tau_c = ctl.update(0.0, k * theta, theta, theta_dot, T,
                           tau_applied=applied if on_applied and i > 0 else None)
        queue.append(tau_c)
        applied = queue.popleft()
        sim.step(applied, 0.0, 0.0, T)
        out[i] = tau_c
    return out
