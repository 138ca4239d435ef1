"""The arm's MuJoCo model: the project's MJCF (``sea_arm.xml``) with the parameters written in.

:func:`load_arm_model` compiles the file and writes :class:`~mrfob_sim.core.arm.params.
ArmParams` into the model: J_m as each rotor's armature, k as each spring tendon's stiffness,
the RK4 step, and the surface plane through the end effector at the contact pose. The plant
and the outer loop each build their own instance from the same file (the outer loop's, if
asked, with link masses scaled to give it a model error).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from pathlib import Path

import mujoco
import numpy as np

from mrfob_sim.core.arm.params import ARM_JOINTS, ArmParams

__all__ = ['MJCF_PATH', 'ArmIndex', 'load_arm_model', 'surface_frame']

MJCF_PATH = Path(__file__).resolve().parent / 'sea_arm.xml'


@dataclass(frozen=True)
class ArmIndex:
    """Where each quantity of the arm lives in the model (hinges only: qpos index = dof)."""

    rot: np.ndarray  # dof (= qpos) index of each joint's rotor theta_i
    lnk: np.ndarray  # dof (= qpos) index of each joint's link q_i
    spring: np.ndarray  # tendon index of each joint's spring theta_i - q_i
    links: np.ndarray  # body index of link1 ... link6
    ee: int  # site: end effector
    surface: int  # site: a point of the surface plane, z axis = its normal
    contact: int  # actuator: the surface force on the end effector


def _index(m: mujoco.MjModel) -> ArmIndex:
    def joint(name: str) -> int:
        j = m.joint(name)
        if int(m.jnt_type[j.id]) != int(mujoco.mjtJoint.mjJNT_HINGE):
            msg = f'{MJCF_PATH.name}: joint {name} must be a hinge'
            raise ValueError(msg)
        if int(j.qposadr[0]) != int(j.dofadr[0]):
            msg = f'{MJCF_PATH.name}: joint {name} has qpos index != dof index'
            raise ValueError(msg)
        return int(j.dofadr[0])

    return ArmIndex(
        rot=np.array([joint(f'{j}_motor') for j in ARM_JOINTS], dtype=np.int64),
        lnk=np.array([joint(j) for j in ARM_JOINTS], dtype=np.int64),
        spring=np.array([m.tendon(f'spring{i + 1}').id for i in range(len(ARM_JOINTS))],
                        dtype=np.int64),
        links=np.array([m.body(f'link{i + 1}').id for i in range(len(ARM_JOINTS))],
                       dtype=np.int64),
        ee=int(m.site('ee').id), surface=int(m.site('surface').id),
        contact=int(m.actuator('surface_contact').id))


def surface_frame(tilt: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (normal n, quaternion w x y z) of a plane tilted by ``tilt`` [rad] about world x."""
    n = np.array([0.0, -math.sin(tilt), math.cos(tilt)])
    quat = np.array([math.cos(tilt / 2.0), math.sin(tilt / 2.0), 0.0, 0.0])
    return n, quat


def load_arm_model(params: ArmParams | None = None,
                   mass_scale: Sequence[float] | None = None
                   ) -> tuple[mujoco.MjModel, ArmIndex]:
    """Compile ``sea_arm.xml`` with ``params`` written in; return (model, index).

    ``mass_scale`` (one factor per link, > 0) multiplies each link's mass and inertia: a model
    error for the outer loop's own instance (the plant always uses the file's masses).
    """
    params = ArmParams() if params is None else params
    m = mujoco.MjModel.from_xml_path(str(MJCF_PATH))
    idx = _index(m)
    for j, (act, dof, ten) in enumerate(zip(params.actuators, idx.rot, idx.spring,
                                            strict=True)):
        m.dof_armature[dof] = act.J_m
        m.tendon_stiffness[ten] = act.k
        if float(m.tendon_lengthspring[ten, 0]) != 0.0:
            msg = f'{MJCF_PATH.name}: spring{j + 1} must have springlength 0'
            raise ValueError(msg)
    if mass_scale is not None:
        scale = [float(s) for s in mass_scale]
        if len(scale) != len(idx.links) or not all(s > 0.0 and math.isfinite(s) for s in scale):
            msg = f'mass_scale needs {len(idx.links)} finite factors > 0, got {mass_scale!r}'
            raise ValueError(msg)
        for b, s in zip(idx.links, scale, strict=True):
            m.body_mass[b] *= s
            m.body_inertia[b] *= s
    m.opt.timestep = params.h
    # The surface: through the end effector at the contact pose, normal tilted about x.
    d = mujoco.MjData(m)
    d.qpos[idx.lnk] = params.contact_pose
    d.qpos[idx.rot] = params.contact_pose
    mujoco.mj_kinematics(m, d)
    n, quat = surface_frame(params.surface_tilt)
    point = d.site_xpos[idx.ee] + params.surface_offset * n
    m.site_pos[idx.surface] = point
    m.site_quat[idx.surface] = quat
    plate = m.geom('surface_plate').id
    m.geom_pos[plate] = point
    m.geom_quat[plate] = quat
    # The compiler marked both frames as the world's (no offset rotation in the file), and
    # the kinematics would then ignore the quaternions just written.
    m.site_sameframe[idx.surface] = int(mujoco.mjtSameFrame.mjSAMEFRAME_NONE)
    m.geom_sameframe[plate] = int(mujoco.mjtSameFrame.mjSAMEFRAME_NONE)
    mujoco.mj_setConst(m, d)
    return m, idx
