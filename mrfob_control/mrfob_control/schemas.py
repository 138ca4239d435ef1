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
    from_field,
    ParameterSpec,
    rate_spec,
    SCHEDULING,
    Schema,
    spec,
    timing_spec,
)

__all__ = ['CONTROLLER', 'REFERENCE']

_VAL = TABLE_I['validation']


def _model(name: str) -> ParameterSpec:
    return from_field(ControllerParams, f'model.{name}', le=1e6, description=(
        f'model-based compensation: identified {name} of eq. (21)'))


CONTROLLER = Schema('controller', (
    timing_spec('realtime: wall-clock timer; lockstep: timer on simulation time, one tick per '
                'actuator step'),
    rate_spec(2000.0, 'controller rate'),
    from_field(ControllerParams, 'compensation', name='mode'),
    from_field(ControllerParams, 'J_r', le=1e6),
    from_field(ControllerParams, 'f_r', le=1e6),
    from_field(ControllerParams, 'omega_q', le=1e7),
    from_field(ControllerParams, 'pd.P', name='P', le=1e4),
    from_field(ControllerParams, 'pd.D', name='D', le=1e3),
    from_field(ControllerParams, 'pd.omega_d', name='omega_d', le=1e7, allow_inf=False,
               description='PD derivative filter cut-off omega_d'),
    from_field(ControllerParams, 'velocity'),
    from_field(ControllerParams, 'velocity_params.omega_v', name='omega_v', le=1e7,
               allow_inf=False, description='velocity estimator cut-off omega_v'),
    # The node always clamps: "no limit" is not offered to a robot (default 50 N m).
    from_field(ControllerParams, 'tau_max', le=1e6, allow_inf=False, default=50.0),
    *(_model(n) for n in ('f_m', 'f_c', 'f_s', 'v_s', 'v_eps')),
    spec('J_m', 'double', _VAL['J_m'], 'nominal actuator inertia J_m the passivity guard '
         'checks J_r against', 'kg m^2', gt=0.0, le=1e6, read_only=True),
    spec('k', 'double', _VAL['k'], 'nominal series stiffness k for the passivity guard',
         'N m/rad', gt=0.0, le=1e9, read_only=True),
    spec('allow_non_passive', 'bool', False, 'accept MR-FOB settings that break the passivity '
         'conditions (warns)'),
    spec('stale_periods', 'integer', 4, 'realtime: zero torque when the newest actuator state '
         'is older than this many periods', '1', ge=1, le=100000),
    spec('trigger', 'string', 'timer', 'realtime: timer = tick on the rate_hz timer with the '
         "newest actuator state (the paper's sampled controller; the state waits up to one "
         'period for the timer); state = tick on each new actuator state (no wait; the timer '
         'then only flags stale input); lockstep ignores it', choices=('timer', 'state'),
         read_only=True),
    spec('wait_for_reference', 'bool', True, 'lockstep: wait for tau_ref stamped t_k before '
         'ticking', read_only=True),
    *SCHEDULING,
))

REFERENCE = Schema('reference', (
    timing_spec('realtime: own timer; lockstep: one sample per /clock step'),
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
    rate_spec(100.0, 'publication rate of tau_ref; lockstep: the controller rate',
              read_only=False),
    *SCHEDULING,
))
