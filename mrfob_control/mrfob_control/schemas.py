"""Parameter schemas of the controller and reference nodes (see :mod:`mrfob_control.schema`).

Core-fed parameters take default, unit and rule from the core dataclass field they feed
(:class:`~mrfob_control.core.compensation.ControllerParams`,
:class:`~mrfob_control.core.reference.ReferenceProfile`); the schema adds a finite sanity
bound where the core allows anything (a node parameter of 1e300 is a typo, not a setting).
"""

from __future__ import annotations

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.reference import ReferenceProfile
from mrfob_control.core.table_i import TABLE_I
from mrfob_control.schema import (
    ENTRY_NAME,
    for_joints,
    from_field,
    joints_spec,
    ParameterSpec,
    rate_spec,
    SCHEDULING,
    Schema,
    spec,
    timing_spec,
    TOPIC_NAME,
)

__all__ = [
    'CONTROLLER',
    'CONTROLLER_JOINT',
    'INTERFACES',
    'REFERENCE',
    'controller_schema',
    'reference_schema',
]

_VAL = TABLE_I['validation']
INTERFACES = ('mrfob', 'joint_state')


def _model(name: str) -> ParameterSpec:
    return from_field(ControllerParams, f'model.{name}', le=1e6, description=(
        f'model-based compensation: identified {name} of eq. (21)'))


def _interface(description: str) -> ParameterSpec:
    return spec('interface', 'string', 'mrfob', description, choices=INTERFACES,
                read_only=True)


_CONTROLLER_NODE = (
    timing_spec('realtime: wall-clock timer; lockstep: timer on simulation time, one tick per '
                'actuator step'),
    rate_spec(2000.0, 'controller rate'),
    joints_spec("joints this controller drives, in the order of the joint_state profile's "
                'command and reference arrays; with more than one, per-joint parameters are '
                'named <joint>.<name> (joint2.J_r)'),
    _interface('mrfob: mrfob_interfaces messages (one joint: actuator_state, tau_ref -> '
               'tau_m_cmd); joint_state: the ros2_control conventions (sensor_msgs/JointState '
               'on joint_states, std_msgs/Float64MultiArray reference on ~/reference and '
               'effort commands on commands_topic)'),
    spec('commands_topic', 'string', '/effort_controller/commands', 'joint_state: topic of '
         'the effort commands (a ForwardCommandController with interface_name effort)',
         read_only=True, pattern=TOPIC_NAME),
    # A stability guard, not a link watchdog: computing on a state this old is a loop delay
    # the force loop does not tolerate (with 50 ms, two CPU hogs drove tau_frc_hat to
    # hundreds of N m and saturated tau_m; docs/reliability.md), so it stays a few periods.
    spec('stale_periods', 'integer', 4, 'realtime: zero torque when the newest actuator state '
         'is older than this many periods; a tick or state interval longer than this resumes '
         'the observer bumplessly, so keep it above the interval of your states', '1', ge=1,
         le=100000),
    # A time, not periods: the sampled loop's stability bound is one (offline, Fig. 7 with a
    # one-sample delay: MR-FOB breaks at 6 ms, PD at 10 ms; docs/realtime.md, "A starved
    # controller"). 2 ms keeps every Fig. 7 controller stable up to 40 ms between ticks.
    spec('gain_scale_interval', 'double', 0.002, 'realtime: when the commands are held longer '
         "than this (the time-weighted mean of the intervals between the controller's ticks "
         'over the last 0.1 s; never less than one period), P, D and omega_q are scaled by '
         'gain_scale_interval / hold, so that a loop starved of CPU degrades towards the '
         'feed-forward instead of going unstable; 0: never scale. With trigger = state and '
         'states further apart than this, the gains stay scaled: raise it or set 0', 's',
         ge=0.0, le=10.0),
    spec('trigger', 'string', 'timer', 'realtime: timer = tick on the rate_hz timer with the '
         "newest actuator state (the paper's sampled controller; the state waits up to one "
         'period for the timer); state = tick on each new actuator state (no wait; the timer '
         'then only flags stale input; the default of a controller composed in one process '
         'with its plant: compose, bringup --processes one); lockstep ignores it',
         choices=('timer', 'state'),
         read_only=True),
    spec('wait_for_reference', 'bool', True, 'lockstep: wait for tau_ref stamped t_k before '
         'ticking', read_only=True),
    spec('autostart', 'bool', True, 'configure and activate at start (a managed node left '
         'unconfigured waits for ros2 lifecycle set)', read_only=True),
    *SCHEDULING,
)

CONTROLLER_JOINT = (
    from_field(ControllerParams, 'compensation', name='mode'),
    from_field(ControllerParams, 'J_r', le=1e6),
    from_field(ControllerParams, 'f_r', le=1e6),
    from_field(ControllerParams, 'omega_q', le=1e7),
    from_field(ControllerParams, 'pd.P', name='P', le=1e4),
    from_field(ControllerParams, 'pd.D', name='D', le=1e3),
    from_field(ControllerParams, 'pd.omega_d', name='omega_d', le=1e7, allow_inf=False,
               description='PD derivative filter cut-off omega_d'),
    from_field(ControllerParams, 'pd.derivative_on', name='derivative_on'),
    from_field(ControllerParams, 'velocity'),
    from_field(ControllerParams, 'velocity_params.omega_v', name='omega_v', le=1e7,
               allow_inf=False, description='velocity estimator cut-off omega_v'),
    # The node always clamps: "no limit" is not offered to a robot (default 50 N m).
    from_field(ControllerParams, 'tau_max', le=1e6, allow_inf=False, default=50.0),
    from_field(ControllerParams, 'tau_rate_max', le=1e9),
    *(_model(n) for n in ('f_m', 'f_c', 'f_s', 'v_s', 'v_eps')),
    spec('J_m', 'double', _VAL['J_m'], 'nominal actuator inertia J_m the passivity guard '
         'checks J_r against', 'kg m^2', gt=0.0, le=1e6, read_only=True),
    spec('k', 'double', _VAL['k'], 'nominal series stiffness k for the passivity guard',
         'N m/rad', gt=0.0, le=1e9, read_only=True),
    spec('allow_non_passive', 'bool', False, 'accept MR-FOB settings that break the passivity '
         'conditions (warns)'),
    spec('theta_source', 'string', '', "joint_state: the JointState entry whose position and "
         "velocity are this joint's motor angle theta and theta' ('': the joint's own name)",
         read_only=True, pattern=ENTRY_NAME),
    spec('tau_e_source', 'string', '', 'joint_state: the JointState entry whose effort is this '
         "joint's spring torque tau_e ('': the joint's own name)", read_only=True,
         pattern=ENTRY_NAME),
)


def controller_schema(joints) -> Schema:
    """Return the controller's parameters for ``joints`` (plain names for one joint)."""
    return for_joints('controller', _CONTROLLER_NODE, CONTROLLER_JOINT, joints)


_REFERENCE_NODE = (
    timing_spec('realtime: own timer; lockstep: one sample per /clock step'),
    joints_spec('joints the reference is for (joint_state: the order of its array)'),
    _interface('mrfob: mrfob_interfaces/TorqueReference on tau_ref (one joint); joint_state: '
               'std_msgs/Float64MultiArray on controller/reference, one value per joint'),
    rate_spec(100.0, 'publication rate of tau_ref; lockstep: the controller rate',
              read_only=False),
    *SCHEDULING,
)

REFERENCE_JOINT = (
    from_field(ReferenceProfile, 'kind', name='profile'),
    from_field(ReferenceProfile, 'offset', ge=-1e3, le=1e3),
    from_field(ReferenceProfile, 'amplitude', ge=-1e3, le=1e3),
    from_field(ReferenceProfile, 'frequency', le=1e4),
    from_field(ReferenceProfile, 'frequency_end', le=1e4),
    from_field(ReferenceProfile, 't_end', le=1e6),
    from_field(ReferenceProfile, 't_step', le=1e6),
    # The table's points are fixed at start-up (a protocol file, e.g. the identification
    # protocol); the node builds the profile with them (see reference_node). Default: one
    # point (0 s, 0 N m), since an unset parameter breaks the get_parameters service
    # (ros2 param dump).
    spec('table_t', 'double_array', [0.0], 'table: times of the points, >= 0, strictly '
         'increasing', 's', ge=0.0, le=1e6, read_only=True),
    spec('table_tau_ref', 'double_array', [0.0], 'table: tau_ref at table_t (piecewise-linear '
         'in between, held outside)', 'N m', ge=-1e3, le=1e3, read_only=True),
)


def reference_schema(joints) -> Schema:
    """Return the reference node's parameters for ``joints``."""
    return for_joints('reference', _REFERENCE_NODE, REFERENCE_JOINT, joints)


CONTROLLER = controller_schema(['joint1'])  # the default: one joint, plain names
REFERENCE = reference_schema(['joint1'])
