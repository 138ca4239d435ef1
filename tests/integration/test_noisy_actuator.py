"""Measurement noise through the nodes: on actuator_state only, never in the physics."""

from __future__ import annotations

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.pd import PDParams
from mrfob_control.ros.timing import ns_from_stamp, state_qos
from mrfob_interfaces.msg import ActuatorState
from mrfob_tools.offline.scenario import ControllerSpec
from mrfob_tools.stack import run_stack
import numpy as np
from rclpy.node import Node
from short_scenarios import compressed_fig7

NOISE = {'noise.theta': 1e-4, 'noise.theta_dot': 2e-3, 'noise.tau_e': 5e-3, 'noise.seed': 5}
# tau_m = tau_ref whatever is measured (P = D = 0, no compensation): the physics cannot depend
# on the noise, so it must be bit-identical to the run without noise.
OPEN_LOOP = ControllerSpec('open loop', ControllerParams(compensation='none',
                                                         pd=PDParams(P=0.0, D=0.0)))


def _run(overrides):
    rows = {'actuator_state': {}, 'sim_coupling': {}}

    def extra(context):
        node = Node('noise_probe', context=context)
        for topic, store in rows.items():
            node.create_subscription(
                ActuatorState, topic,
                lambda m, s=store: s.setdefault(ns_from_stamp(m.header.stamp),
                                                (m.theta, m.theta_dot, m.tau_e, m.tau_m)),
                state_qos('lockstep'))
        return [node]

    sc = compressed_fig7(duration=0.4, switch_at=0.2, frequency=5.0)
    # actuator_state subscribers: controller and probe (the environment is coupled in memory).
    subscribers = 2
    run_stack(sc, OPEN_LOOP, extra_nodes=extra, collect=True, timeout=120.0, drain=0.2,
              actuator_overrides={**overrides, 'lockstep_timeout': 60.0, 'start_delay': 0.3,
                                  'wait_for_subscribers': subscribers})
    return {k: np.array([v[s] for s in sorted(v)]) for k, v in rows.items() if v}


def test_noise_reaches_the_measurements_only():
    """The exact state equals a noise-free run bit for bit; the difference has the set std."""
    clean = _run({})
    noisy = _run(NOISE)
    assert 'sim_coupling' not in clean  # only published when there is noise
    exact, measured = noisy['sim_coupling'], noisy['actuator_state']
    assert exact.shape == measured.shape == clean['actuator_state'].shape == (801, 4)
    np.testing.assert_array_equal(exact, clean['actuator_state'])
    err = measured - exact
    np.testing.assert_array_equal(err[:, 3], 0.0)  # tau_m (applied) carries no noise
    np.testing.assert_allclose(err[:, :3].std(axis=0), [1e-4, 2e-3, 5e-3], rtol=0.15)
    assert np.ptp(exact[:, 0]) > 10 * 1e-4  # the actuator moved: not a comparison of zeros
    again = _run(NOISE)
    np.testing.assert_array_equal(again['actuator_state'], measured)  # seeded: repeatable
