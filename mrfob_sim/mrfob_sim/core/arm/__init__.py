"""The six-joint series-elastic arm on MuJoCo (ROS-free): model, plant, outer loop.

- :mod:`.params`: :class:`ArmParams`, :class:`SurfaceParams`, :class:`SurfaceSchedule`;
- :mod:`.model`: the project's MJCF (``sea_arm.xml``) compiled with the parameters;
- :mod:`.kernels`: the jitted RK4 (MuJoCo's dynamics, the project's friction and contact);
- :mod:`.plant`: :class:`ArmPlant`, arrays in and out, ``advance(n_steps)``;
- :mod:`.outer_loop`: :class:`OuterLoop`, tau_ref = g(q) + J^T F_d from its own model;
- :mod:`.force`: :class:`PushProfile`, the push F_d(t) of the experiment and the node;
- :mod:`.joints`: :class:`ArmJoints`, the plant as the ROS plant drivers drive it.
"""

from .force import PushProfile
from .joints import ArmJoints
from .model import ArmIndex, load_arm_model, MJCF_PATH, surface_frame
from .params import (
    ARM_JOINTS,
    ArmParams,
    CONTACT_POSE,
    critical_damping,
    SurfaceParams,
    SurfaceSchedule,
)
from .plant import ArmPlant, static_rotor_angles

__all__ = [
    'ARM_JOINTS',
    'CONTACT_POSE',
    'MJCF_PATH',
    'ArmIndex',
    'ArmJoints',
    'ArmParams',
    'ArmPlant',
    'PushProfile',
    'SurfaceParams',
    'SurfaceSchedule',
    'critical_damping',
    'load_arm_model',
    'static_rotor_angles',
    'surface_frame',
]
