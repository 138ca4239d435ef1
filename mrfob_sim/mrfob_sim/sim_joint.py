"""One simulated series-elastic actuator of the actuator node: its plant and its topics.

Each joint of the actuator node's ``joints`` is an independent SEA of eq. (1) with its own
parameters (inertia, spring, torque limit, friction) and its own environment (its partner in
the environment node): it publishes ``actuator_state`` and ``sim_ground_truth`` and listens to
``environment_state`` (``<joint>/...`` with more than one joint), as one actuator does.
"""

from __future__ import annotations

import math

from mrfob_control.core.friction import friction_from_preset
from mrfob_control.core.limits import saturate
from mrfob_control.ros.timing import NewestSample, ns_from_stamp, set_stamp
from mrfob_control.ros.wire import create_fast_publisher, create_fast_subscription
from mrfob_interfaces.msg import ActuatorState, EnvironmentState, SimGroundTruth
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.integrator import COUPLING_SPLIT_EXTRAPOLATE, X_E_FRC, X_THETA, \
    X_THETA_DOT, X_Z
from mrfob_sim.core.plant import ActuatorSim
from mrfob_sim.plant_clock import MAX_EXTRAPOLATION
from mrfob_sim.core.sensor_noise import SensorNoise, SensorNoiseParams
from mrfob_sim.schemas import FRICTION_OVERRIDES, NOISE

__all__ = ['SimJoint', 'topic']


def topic(joints, joint: str, name: str) -> str:
    """Return topic ``name`` of ``joint``: plain for one joint, ``<joint>/<name>`` for several."""
    return name if len(joints) == 1 else f'{joint}/{name}'


class SimJoint:
    """One SEA: ActuatorSim, friction, torque limit, its state/truth publishers."""

    def __init__(self, node, joints, name: str, values: dict, coupling: str, h: float,
                 qos, out_qos, env_callback, seed: int = 0, events=None) -> None:
        self.name = name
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
        self.sim = ActuatorSim(self.params, self.friction, coupling=coupling, h=h)
        self.state_pub = create_fast_publisher(
            node, ActuatorState, topic(joints, name, 'actuator_state'), out_qos)
        self.truth_pub = create_fast_publisher(
            node, SimGroundTruth, topic(joints, name, 'sim_ground_truth'), out_qos)
        create_fast_subscription(node, EnvironmentState, topic(joints, name, 'environment_state'),
                                 lambda msg, j=self: env_callback(j, msg), qos,
                                 event_callbacks=events)
        self.noise = SensorNoise(SensorNoiseParams(**{n: values['noise.' + n] for n in NOISE},
                                                   seed=seed))
        # The exact state for the simulated environment when actuator_state is noisy: the
        # environment node then listens to sim_coupling (-r actuator_state:=sim_coupling).
        self.coupling_pub = create_fast_publisher(
            node, ActuatorState, topic(joints, name, 'sim_coupling'), out_qos) \
            if self.noise.params.enabled else None
        # Published message objects are reused where nothing keeps them (building one costs
        # more than filling it); publish() serializes at once.
        self.state_out = ActuatorState()
        self.truth_out = SimGroundTruth()
        self.last_state = self.state_out  # the state published last (for JointState)
        self.env_in = NewestSample()  # realtime: (q, q_dot, stamp [ns])
        self.env_in.value = (0.0, 0.0, None)
        self.env_dead_ns = None  # realtime: when its environment's writer was known dead [ns]
        self.applied = 0.0  # torque applied over the last period [N m]
        self.saturated = False

    def clamp(self, tau: float, logger) -> float:
        """Return the command clamped to +-tau_max (0 N m for a non-finite one)."""
        if not math.isfinite(tau):
            logger.error(f'{self.name}: non-finite torque command {tau}; applying 0 N m',
                         throttle_duration_sec=1.0)
            self.saturated = False
            return 0.0
        self.saturated = abs(tau) > self.tau_max
        return saturate(tau, self.tau_max)

    def partner(self, t_ns: int) -> tuple[float, float]:
        """Return the environment's (q, q_dot) at plant time t_ns (realtime).

        With split_extrapolate the spring end moves on at q_dot between the environment's
        states, for at most MAX_EXTRAPOLATION (a lost environment is then held, not run away).
        """
        q, q_dot, stamp_ns = self.env_in.value
        if stamp_ns is None or self.sim.coupling != COUPLING_SPLIT_EXTRAPOLATE:
            return q, q_dot
        age = min(max(t_ns - stamp_ns, 0) * 1e-9, MAX_EXTRAPOLATION)
        return q + q_dot * age, q_dot

    def offer_environment(self, msg: EnvironmentState, now_ns: int) -> bool:
        """Realtime: keep the newest environment state; False for a delayed one (dropped)."""
        stamp = msg.header.stamp
        return self.env_in.offer(stamp, (msg.q, msg.q_dot, ns_from_stamp(stamp)), now_ns)

    def publish_truth(self, enabled: bool, tau: float, q: float, stamp_ns: int) -> None:
        """Publish the friction torque and energy at t_k for the torque applied from t_k."""
        if not enabled:
            return
        x = self.sim.x
        tau_e = self.params.k * (x[X_THETA] - q)
        truth = self.truth_out
        set_stamp(truth.header.stamp, stamp_ns)
        truth.tau_frc = float(self.friction.torque(x[X_THETA_DOT], x[X_Z], tau - tau_e))
        truth.z = float(x[X_Z])
        truth.e_frc = float(x[X_E_FRC])
        self.truth_pub.publish(truth)

    def state_msg(self, stamp_ns: int, q: float, flags: tuple[bool, bool],
                  msg: ActuatorState) -> ActuatorState:
        """Fill ``msg`` (every field) with the state at ``stamp_ns``; return it.

        ``flags`` = (command_timeout, environment_lost) of the period that ended there.
        """
        x = self.sim.x
        set_stamp(msg.header.stamp, stamp_ns)
        theta, theta_dot = float(x[X_THETA]), float(x[X_THETA_DOT])
        tau_e = float(self.params.k * (x[X_THETA] - q))
        if self.coupling_pub is not None:  # noisy sensors: the environment gets the exact state
            exact = ActuatorState(header=msg.header, theta=theta, theta_dot=theta_dot,
                                  tau_e=tau_e, tau_m=float(self.applied))
            self.coupling_pub.publish(exact)
            theta, theta_dot, tau_e = self.noise.measure(stamp_ns, theta, theta_dot, tau_e)
        msg.theta, msg.theta_dot, msg.tau_e = theta, theta_dot, tau_e
        msg.tau_m = float(self.applied)
        msg.command_timeout, msg.environment_lost = flags
        msg.saturated = self.saturated
        msg.loop_latency = math.nan
        return msg
