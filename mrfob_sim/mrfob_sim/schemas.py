"""Parameter schemas of the simulated actuator and environment nodes (:mod:`mrfob_control.schema`).

Physical parameters take default, unit and rule from the core dataclass field they describe
(:class:`~mrfob_sim.core.actuator.ActuatorParams`, the friction models of
:mod:`mrfob_control.core.friction`, :class:`~mrfob_sim.core.environment.EnvironmentParams`);
defaults are Table I (validation column).
"""

from __future__ import annotations

import math

from mrfob_control.core.friction import FRICTION_MODELS, LuGreFriction, StribeckFriction
from mrfob_control.core.table_i import COLUMNS
from mrfob_control.schema import (
    for_joints,
    from_field,
    joints_spec,
    rate_spec,
    SCHEDULING,
    Schema,
    spec,
    timing_spec,
    TOPIC_NAME,
)
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentParams
from mrfob_sim.core.integrator import COUPLINGS, DEFAULT_DT
from mrfob_sim.core.sensor_noise import SensorNoiseParams

__all__ = [
    'ACTUATOR',
    'ACTUATOR_JOINT',
    'ENVIRONMENT',
    'ENVIRONMENT_JOINT',
    'FRICTION_OVERRIDES',
    'NOISE',
    'SCHEDULE',
    'actuator_schema',
    'environment_schema',
]

# friction.<name> overrides one value of the friction_preset; NaN: from the preset.
FRICTION_OVERRIDES = ('f_m', 'f_c', 'f_s', 'v_s', 'sigma_0', 'sigma_1', 'v_eps')


def _override(name: str):
    cls = LuGreFriction if name.startswith('sigma') else StribeckFriction
    base = from_field(cls, name, feeds=False)
    return from_field(cls, name, name=f'friction.{name}', read_only=True, default=math.nan,
                      optional=True, feeds=False,
                      description=f'{base.description}; NaN: from friction_preset')


# noise.<channel>: measurement noise on actuator_state (mrfob_sim.core.sensor_noise).
NOISE = ('theta', 'theta_dot', 'tau_e')


def _noise(name: str):
    return from_field(SensorNoiseParams, name, name=f'noise.{name}', le=1e3, read_only=True,
                      feeds=False, description=f'simulated sensor: white Gaussian '
                      f'measurement noise (std) on the published {name}; 0 = exact (the '
                      'physics always uses the exact state)')


def _h(description: str):
    return spec('h', 'double', DEFAULT_DT, description, 's', ge=1e-7, le=1e-1, read_only=True)


def _coupling(description: str):
    return spec('coupling', 'string', 'split_extrapolate', description + '; split_*: each '
                'side forms the spring torque from the partner value at the period start '
                '(what two processes exchanging states can compute); monolithic: one RK4 '
                'over both sides, for an actuator and environment in one process (coupled in '
                'memory, mrfob_sim.plant_link)', choices=tuple(COUPLINGS), read_only=True)


_ACTUATOR_NODE = (
    timing_spec('realtime: wall-clock timer; lockstep: owns /clock and steps when command and '
                'environment state arrived'),
    rate_spec(2000.0, 'control period rate'),
    joints_spec('the simulated series-elastic actuators, one per joint (each with its own '
                'parameters: <joint>.<name> with more than one); in the joint_state profile '
                'the order of the command array'),
    spec('interface', 'string', 'mrfob', 'mrfob: TorqueCommand on tau_m_cmd (one joint); '
         'joint_state: publishes sensor_msgs/JointState on joint_states (position theta, '
         "velocity theta', effort tau_e) and takes std_msgs/Float64MultiArray effort commands "
         'on commands_topic, as a ros2_control robot with joint_state_broadcaster and an '
         'effort ForwardCommandController', choices=('mrfob', 'joint_state'), read_only=True),
    spec('commands_topic', 'string', '/effort_controller/commands', 'joint_state: topic of '
         'the effort commands', read_only=True, pattern=TOPIC_NAME),
    _h('RK4 integration step; the control period must be a multiple of it'),
    _coupling('how the spring torque is formed from the partner value (must match the '
              'environment node)'),
    # How long a late controller's command stays applied. 50 ms (above the longest idle
    # arrival gap, 34 ms, so that only a real loss would cut) let a starved force loop go
    # unstable: up to 173 N m of tau_e beside two CPU hogs and 14 N m idle (no ros2 param
    # set), where 20 ms gave 17 and 1.4 N m, run side by side (docs/reliability.md, "How
    # long a command is held").
    spec('command_timeout', 'double', 0.02, 'realtime: zero torque when the newest command is '
         "older than this (it bounds how long a late controller's command stays applied)",
         's', ge=1e-4, le=10.0),
    # A lost environment node must be flagged and fail safe (not stepped against a frozen q);
    # realtime only, lockstep waits for the environment state anyway.
    spec('environment_timeout', 'double', 0.075, 'realtime: once an environment state was '
         'received, zero torque and environment_lost when the newest one is older than this',
         's', ge=1e-4, le=10.0),
    spec('watch_writers', 'bool', True, 'realtime: watch the processes of the command and '
         "environment writers on this host (mrfob_control.ros.writers): when an input's "
         'every writer process is gone, 0 N m at once (command_timeout / environment_lost) '
         'instead of after command_timeout / environment_timeout; a stalled but live writer '
         'is left to the timeouts, a writer on another host too', read_only=True),
    spec('catch_up_limit', 'double', 0.1, 'realtime: the plant integrates the wall time that '
         'elapsed since its last step, but at most this much per tick; a longer stall of the '
         'node loses the rest (an overrun: counted on /diagnostics, warned)', 's', ge=1e-3,
         le=10.0),
    spec('lockstep_resend', 'double', 0.05, 'lockstep: re-send the state after waiting this '
         'long (wall time)', 's', ge=1e-3, le=10.0),
    spec('lockstep_timeout', 'double', 5.0, 'lockstep: run the period at zero torque when no '
         'command came within this wall time; simulation time stands still meanwhile, so a '
         'long wait costs no physics, while a short one can fire on a merely slow, overloaded '
         'executor and make the run differ', 's', ge=1e-3, le=60.0),
    spec('publish_ground_truth', 'bool', True, 'publish sim_ground_truth (true friction torque '
         'and energy) for every period; false saves about a tenth of a lockstep step',
         read_only=True),
    spec('wait_for_subscribers', 'integer', 0, 'lockstep: start only once actuator_state has '
         'this many subscribers (e.g. controller, environment, recorder)', '1', ge=0, le=1000,
         read_only=True),
    spec('start_delay', 'double', 0.0, 'lockstep: then wait this long before the first step, '
         'so that late subscribers are matched (wall time)', 's', ge=0.0, le=60.0,
         read_only=True),
    spec('duration', 'double', 0.0, 'lockstep: stop at this simulation time; 0 = run until '
         'stopped', 's', ge=0.0, le=1e7, read_only=True),
    spec('noise.seed', 'integer', 0, 'seed of the measurement noise generator (joint i: '
         'seed + i)', '1', ge=0, le=2**31 - 1, read_only=True),
    *SCHEDULING,
)

ACTUATOR_JOINT = (
    from_field(ActuatorParams, 'J_m', le=1e6, read_only=True, feeds=False),
    from_field(ActuatorParams, 'k', le=1e9, read_only=True, feeds=False),
    from_field(ActuatorParams, 'tau_max', le=1e6, allow_inf=False, default=50.0, feeds=False),
    spec('friction_model', 'string', 'stribeck', 'friction model of the simulated motor',
         choices=FRICTION_MODELS, read_only=True),
    spec('friction_preset', 'string', 'validation', 'Table I column the friction parameters '
         'come from', choices=COLUMNS, read_only=True),
    *(_override(n) for n in FRICTION_OVERRIDES),
    *(_noise(n) for n in NOISE),
)


def actuator_schema(joints) -> Schema:
    """Return the actuator node's parameters for ``joints`` (plain names for one joint)."""
    return for_joints('actuator', _ACTUATOR_NODE, ACTUATOR_JOINT, joints)


_SCHEDULE_DOC = {
    'schedule_t': ('switch times, increasing, > 0', 's'),
    'schedule_J_e': ('J_e from each switch on', 'kg m^2'),
    'schedule_k_e': ('k_e from each switch on', 'N m/rad'),
    'schedule_zeta': ('zeta from each switch on (damping = zeta)', '-'),
    'schedule_d_e': ('d_e from each switch on (damping = d_e)', 'N m s/rad'),
}
SCHEDULE = tuple(_SCHEDULE_DOC)

_ENVIRONMENT_NODE = (
    timing_spec('realtime: wall-clock timer; lockstep: one step per actuator state, on '
                'simulation time'),
    rate_spec(2000.0, 'control (exchange) rate'),
    joints_spec("the joints whose environments this node renders (as the actuator's joints)"),
    _h('RK4 integration step'),
    _coupling('how the spring torque is formed from the partner value'),
    spec('catch_up_limit', 'double', 0.1, 'realtime: the environment integrates the wall time '
         'elapsed since its last step, but at most this much per tick (overruns counted on '
         '/diagnostics, warned)', 's', ge=1e-3, le=10.0),
    *SCHEDULING,
)

ENVIRONMENT_JOINT = (
    from_field(ActuatorParams, 'k', le=1e9, read_only=True, feeds=False,
               description='series spring stiffness k (as the actuator)'),
    from_field(EnvironmentParams, 'J_e', le=1e6, default=1.0, feeds=False),
    from_field(EnvironmentParams, 'k_e', le=1e9, default=100.0, feeds=False),
    from_field(EnvironmentParams, 'd_e', le=1e9, default=0.0, feeds=False,
               description='environment damping d_e (used when damping = d_e)'),
    from_field(EnvironmentParams, 'zeta', le=1e3, default=1.0, feeds=False,
               description='environment damping ratio zeta, d_e = 2 zeta sqrt(k_e J_e) (used '
               'when damping = zeta; 1 = critically damped)'),
    spec('damping', 'string', 'zeta', 'which parameter gives the damping: zeta (ratio) or d_e '
         '(direct)', choices=('zeta', 'd_e')),
    *(spec(name, 'double_array', None, doc, unit, read_only=True)
      for name, (doc, unit) in _SCHEDULE_DOC.items()),
)


def environment_schema(joints) -> Schema:
    """Return the environment node's parameters for ``joints``."""
    return for_joints('environment', _ENVIRONMENT_NODE, ENVIRONMENT_JOINT, joints)


ACTUATOR = actuator_schema(['joint1'])  # the default: one joint, plain names
ENVIRONMENT = environment_schema(['joint1'])
