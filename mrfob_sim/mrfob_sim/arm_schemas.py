"""Parameter schemas of the arm plant node and the outer loop node (:mod:`mrfob_control.schema`).

Physical parameters take default, unit and rule from the core dataclass field they describe:
per joint the one-joint actuator's (:data:`mrfob_sim.schemas.ACTUATOR_JOINT`: J_m, k, the
friction model; tau_max with the arm's 30 N m), the arm's own from
:class:`~mrfob_sim.core.arm.params.ArmParams` and :class:`~mrfob_sim.core.arm.params.
SurfaceParams`, the outer loop's from :class:`~mrfob_sim.core.arm.outer_loop.HoldGains` and
:class:`~mrfob_sim.core.arm.force.PushProfile`. The timing parameters are the actuator
node's (same drivers, :mod:`mrfob_sim.plant_timing`). Kept apart from
:mod:`mrfob_sim.schemas` so that the one-joint nodes do not import MuJoCo.
"""

from __future__ import annotations

import dataclasses
import math

from mrfob_control.schema import (
    for_joints,
    from_field,
    rate_spec,
    SCHEDULING,
    Schema,
    spec,
    timing_spec,
)
from mrfob_sim.core.arm.force import PushProfile
from mrfob_sim.core.arm.outer_loop import HoldGains
from mrfob_sim.core.arm.params import ARM_JOINTS, ArmParams, CONTACT_POSE, DEFAULT_TAU_MAX, \
    SurfaceParams
from mrfob_sim.schemas import ACTUATOR, ACTUATOR_JOINT, NOISE

__all__ = ['ARM', 'ARM_JOINT', 'OUTER_LOOP', 'SURFACE_SCHEDULE', 'arm_reference_schema',
           'arm_schema', 'outer_loop_schema']

# The soft surface of the arm experiment: k_e 2000 N/m, critically damped on the link side's
# inertia along the normal at the contact pose, 0.125 kg (mrfob_tools.arm.protocol).
_K_SOFT = 2000.0
_D_SOFT = 31.6


def _actuator(name: str, **changes):
    """Return the actuator node's spec ``name`` with ``changes`` (the arm's wording)."""
    return dataclasses.replace(ACTUATOR[name], **changes)


_CONTACT_POSE = spec('contact_pose', 'double_array', list(CONTACT_POSE), 'link angles q at '
                     'which the tool touches the surface: the plant starts at rest there (the '
                     'springs holding gravity), the surface plane goes through the tool there, '
                     'and the outer loop holds the tool pose of it; one per joint', 'rad',
                     ge=-2.0 * math.pi, le=2.0 * math.pi, read_only=True)
_TILT = from_field(ArmParams, 'surface_tilt', read_only=True, feeds=False)

SURFACE_SCHEDULE = ('surface.schedule_t', 'surface.schedule_k_e', 'surface.schedule_d_e')

_ARM_NODE = (
    timing_spec('realtime: wall-clock timer, plant time keeps wall time; lockstep: owns /clock '
                'and steps when the command of the step arrived'),
    rate_spec(2000.0, 'control period rate'),
    _actuator('commands_topic'),
    from_field(ArmParams, 'h', read_only=True, feeds=False,
               description='RK4 step of the arm; the control period must be a multiple of it'),
    _CONTACT_POSE,
    _TILT,
    from_field(ArmParams, 'surface_offset', read_only=True, feeds=False),
    from_field(SurfaceParams, 'k_e', name='surface.k_e', default=_K_SOFT, le=1e9, feeds=False,
               description='surface stiffness k_e from t = 0 (a live change applies from the '
               "next period, keeps the surface's force continuous and ends the schedule)"),
    from_field(SurfaceParams, 'd_e', name='surface.d_e', default=_D_SOFT, le=1e9, feeds=False,
               description='surface damping d_e from t = 0 (default: critically damped on the '
               "0.125 kg the tool's normal sees; live, as surface.k_e)"),
    spec('surface.schedule_t', 'double_array', None, 'times of the surface switches, '
         'increasing, > 0 (the soft-to-stiff switch of the experiment: [10.0])', 's', ge=0.0,
         le=1e7, read_only=True),
    spec('surface.schedule_k_e', 'double_array', None, 'surface stiffness k_e from each '
         'switch on', 'N/m', ge=0.0, le=1e9, read_only=True),
    spec('surface.schedule_d_e', 'double_array', None, 'surface damping d_e from each switch '
         'on', 'N s/m', ge=0.0, le=1e9, read_only=True),
    _actuator('command_timeout'),
    _actuator('watch_writers', description="realtime: watch the processes of the command's "
              'writers on this host (mrfob_control.ros.writers): when every one is gone, 0 N m '
              'at once instead of after command_timeout; a stalled but live writer is left to '
              'the timeout, a writer on another host too'),
    _actuator('catch_up_limit'),
    _actuator('lockstep_resend'),
    _actuator('lockstep_timeout'),
    _actuator('publish_ground_truth', description='publish sim_ground_truth (true friction '
              'torque and energy per joint) and contact_wrench (the surface force on the tool)'),
    _actuator('wait_for_subscribers', description='lockstep: start only once joint_states has '
              'this many subscribers (e.g. controller, outer loop, recorder)'),
    _actuator('start_delay'),
    _actuator('duration'),
    *SCHEDULING,
)

_NOT_FOR_THE_ARM = {'tau_max', *(f'noise.{n}' for n in NOISE)}
ARM_JOINT = (
    *(s for s in ACTUATOR_JOINT if s.name not in _NOT_FOR_THE_ARM),
    dataclasses.replace(ACTUATOR['tau_max'], default=DEFAULT_TAU_MAX),
)


def arm_schema() -> Schema:
    """Return the arm node's parameters (per joint ``<joint>.<name>``, joints of the MJCF)."""
    return for_joints('arm', _ARM_NODE, ARM_JOINT, ARM_JOINTS)


def arm_reference_schema() -> Schema:
    """Return the arm node's parameters with the per-joint ones once, as ``<joint>.<name>``.

    For the parameter reference (docs/parameters.md), where six copies would say nothing more.
    """
    return Schema('arm', (*_ARM_NODE, *(dataclasses.replace(p, name=f'<joint>.{p.name}')
                                        for p in ARM_JOINT)))


def _hold(name: str):
    return from_field(HoldGains, name, name=f'hold.{name}', le=1e6, feeds=False)


def _push(name: str):
    return from_field(PushProfile, name, name=f'push.{name}', le=1e6, feeds=False)


_OUTER_LOOP_NODE = (
    timing_spec('realtime: an update on each new joint state; lockstep: one reference per '
                'step, on the joint state stamped t_k'),
    rate_spec(2000.0, "the controller's rate (lockstep: the step index k of a stamp t_k = k T "
              'and the push at t_k)'),
    _CONTACT_POSE,
    _TILT,
    spec('mass_scale', 'double_array', [1.0] * len(ARM_JOINTS), "a model error of the loop's "
         "own model: each link's mass and inertia times this (1: the plant's), one per link",
         '-', ge=1e-3, le=1e3, read_only=True),
    *(_hold(n) for n in ('K_t', 'D_t', 'K_r', 'D_r')),
    spec('push.step_levels', 'double_array', list(PushProfile().step_levels), 'push F_d of each '
         'force step into the surface (a constant push: one level and push.sine_duration 0)',
         'N', ge=0.0, le=1e4),
    *(_push(n) for n in ('step_duration', 'sine_offset', 'sine_amplitude', 'sine_frequency',
                         'sine_duration')),
    *SCHEDULING,
)


def outer_loop_schema() -> Schema:
    """Return the outer loop node's parameters."""
    return Schema('outer_loop', _OUTER_LOOP_NODE)


ARM = arm_schema()
OUTER_LOOP = outer_loop_schema()
