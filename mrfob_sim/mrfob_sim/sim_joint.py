"""One simulated series-elastic actuator of the actuator node: its parameters and its topics.

Each joint of the actuator node's ``joints`` is an independent SEA of eq. (1) with its own
parameters (inertia, spring, torque limit, friction) and its own environment (its partner in
the environment node). Its state is a row of the node's
:class:`~mrfob_sim.core.joints.PlantJoints` (all joints advance in one kernel call); this
object holds what is per joint around it: the friction model, the torque limit, the sensor
noise, the partner's newest state (apart) and the joint's own topics (``actuator_state``,
``sim_ground_truth``, ``environment_state``; ``<joint>/...`` with more than one joint).
"""

from __future__ import annotations

import math

from mrfob_control.core.friction import friction_from_preset
from mrfob_control.core.limits import saturate
from mrfob_control.ros.timing import NewestSample, ns_from_stamp, Readers
from mrfob_control.ros.wire import codec_for, create_fast_publisher, create_fast_subscription
from mrfob_interfaces.msg import ActuatorState, EnvironmentState, SimGroundTruth
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.sensor_noise import SensorNoise, SensorNoiseParams
from mrfob_sim.schemas import FRICTION_OVERRIDES, NOISE

__all__ = ['SimJoint', 'topic']

_STATE = codec_for(ActuatorState).stamped_packer()
_TRUTH = codec_for(SimGroundTruth).stamped_packer()


def topic(joints, joint: str, name: str) -> str:
    """Return topic ``name`` of ``joint``: plain for one joint, ``<joint>/<name>`` for several."""
    return name if len(joints) == 1 else f'{joint}/{name}'


class SimJoint:
    """One SEA's parameters, friction, torque limit, noise and topics."""

    def __init__(self, node, joints, name: str, values: dict, out_qos, truth: bool,
                 seed: int = 0, always: bool = False) -> None:
        self.name = name
        self._joints = list(joints)
        self._node = node
        overrides = {n: values['friction.' + n] for n in FRICTION_OVERRIDES
                     if not math.isnan(values['friction.' + n])}
        # Raises ValueError naming an override that does not apply to the model.
        self.friction = friction_from_preset(values['friction_model'],
                                             values['friction_preset'], **overrides)
        self.description = (f'friction {values["friction_model"]} ({values["friction_preset"]}'
                            f' preset{", overrides " + str(overrides) if overrides else ""}), '
                            f'J_m {values["J_m"]:g} kg m^2, k {values["k"]:g} N m/rad')
        self.params = ActuatorParams(J_m=values['J_m'], k=values['k'])
        self.tau_max = values['tau_max']
        self.state_pub = create_fast_publisher(
            node, ActuatorState, topic(joints, name, 'actuator_state'), out_qos)
        # Per-joint truth: the mrfob profile (the joint_state profile sends one array).
        self.truth_pub = create_fast_publisher(
            node, SimGroundTruth, topic(joints, name, 'sim_ground_truth'), out_qos) \
            if truth else None
        # Lockstep (``always``) publishes every topic whoever listens: a run's record is whole.
        self.truth_readers = (True if always else Readers(self.truth_pub)) if truth else None
        self.noise = SensorNoise(SensorNoiseParams(**{n: values['noise.' + n] for n in NOISE},
                                                   seed=seed))
        # The exact state for a simulated environment apart when actuator_state is noisy:
        # the environment node then listens to sim_coupling (-r actuator_state:=sim_coupling).
        self.coupling_pub = create_fast_publisher(
            node, ActuatorState, topic(joints, name, 'sim_coupling'), out_qos) \
            if self.noise.params.enabled else None
        self.coupling_readers = (True if always else Readers(self.coupling_pub)) \
            if self.coupling_pub else None
        self.env_sub = None  # apart: the environment's state subscription
        self.env_in = NewestSample()  # realtime, apart: (q, q_dot, stamp [ns])
        self.env_in.value = (0.0, 0.0, None)
        self.env_dead_ns = None  # realtime: when its environment's writer was known dead [ns]
        self.writers = None  # realtime, apart: the environment's writer processes
        self.measured = (0.0, 0.0, 0.0)  # theta, theta_dot, tau_e last published (noisy)
        self.saturated = False  # lockstep: the command of the last step was clamped

    def subscribe_environment(self, qos, callback) -> None:
        """Apart: listen to this joint's environment_state."""
        self.env_sub = create_fast_subscription(
            self._node, EnvironmentState, topic(self._joints, self.name, 'environment_state'),
            lambda msg, j=self: callback(j, msg), qos)

    def unsubscribe_environment(self) -> None:
        """Linked: the environment is integrated in memory, no topic."""
        if self.env_sub is not None:
            self._node.destroy_subscription(self.env_sub)
            self.env_sub = self.writers = None

    def clamp(self, tau: float, logger) -> tuple[float, bool]:
        """Return (the command clamped to +-tau_max, whether it was clamped); 0 N m if NaN."""
        if not math.isfinite(tau):
            logger.error(f'{self.name}: non-finite torque command {tau}; applying 0 N m',
                         throttle_duration_sec=1.0)
            return 0.0, False
        return saturate(tau, self.tau_max), abs(tau) > self.tau_max

    def offer_environment(self, msg: EnvironmentState, now_ns: int) -> bool:
        """Realtime: keep the newest environment state; False for a delayed one (dropped)."""
        stamp = msg.header.stamp
        return self.env_in.offer(stamp, (msg.q, msg.q_dot, ns_from_stamp(stamp)), now_ns)

    def publish_truth(self, stamp_ns: int, tau_frc: float, z: float, e_frc: float) -> None:
        """Publish the friction torque and energy at t_k (for whoever listens)."""
        if self.truth_readers:
            self.truth_pub.publisher.publish(_TRUTH(stamp_ns // 1_000_000_000,
                                                    stamp_ns % 1_000_000_000, tau_frc, z, e_frc))

    def publish_state(self, stamp_ns: int, theta: float, theta_dot: float, tau_e: float,
                      applied: float, flags: tuple[bool, bool, bool], latency: float,
                      send: bool = True) -> None:
        """Publish the state at ``stamp_ns`` (the sensors' view: noisy when noise is set).

        ``flags`` = (command_timeout, saturated, environment_lost) of the period that ended
        there; ``send`` false only records the measurement (what JointState then reports).
        """
        sec, nanosec = stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000
        timed_out, saturated, lost = flags
        if self.coupling_pub is not None:  # noisy sensors: the environment gets the exact state
            if self.coupling_readers:
                self.coupling_pub.publisher.publish(_STATE(sec, nanosec, theta, theta_dot, tau_e,
                                                           applied, timed_out, saturated, lost,
                                                           latency))
            theta, theta_dot, tau_e = self.noise.measure(stamp_ns, theta, theta_dot, tau_e)
        self.measured = (theta, theta_dot, tau_e)
        if send:
            self.state_pub.publisher.publish(_STATE(sec, nanosec, theta, theta_dot, tau_e,
                                                    applied, timed_out, saturated, lost,
                                                    latency))
