"""The identification protocol simulated offline (no nodes): fast records with a known truth."""

from __future__ import annotations

import dataclasses

from mrfob_control.core.friction import friction_from_preset
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_tools.identification.excitation import COMPRESSED
from mrfob_tools.identification.protocol import protocol_scenario
from mrfob_tools.identification.record import ActuatorRecord
from mrfob_tools.offline.runner import simulate
import numpy as np

# Noise as the protocol's default (mrfob_tools.identification.protocol.DEFAULT_NOISE).
NOISE = (1e-4, 2e-3, 5e-3)  # theta [rad], theta_dot [rad/s], tau_e [N m]


def offline_record(model: str = 'stribeck', preset: str = 'validation', *, J_m: float = 0.14,
                   excitation=COMPRESSED, rate_hz: float = 1000.0, noise=NOISE, seed: int = 1,
                   **friction) -> ActuatorRecord:
    """Run the protocol offline with the nodes' split coupling; return what a bag would hold.

    tau_m is shifted to the ActuatorState convention (applied over the period ending at the
    stamp); noise is added to theta, theta_dot, tau_e.
    """
    sc = protocol_scenario(excitation, rate_hz=rate_hz)
    plant = dataclasses.replace(sc.plant, friction=friction_from_preset(model, preset,
                                                                        **friction),
                                actuator=ActuatorParams(J_m=J_m, tau_max=50.0))
    r = simulate(plant, sc.controllers[0].params, sc.reference)
    rng = np.random.default_rng(seed)
    n = r.t.size
    s_th, s_v, s_e = noise
    return ActuatorRecord(
        source=f'offline {model}', t=r.t, theta=r.theta + s_th * rng.standard_normal(n),
        theta_dot=r.theta_dot + s_v * rng.standard_normal(n),
        tau_m=np.concatenate(([0.0], r.tau_m[:-1])),
        tau_e=r.tau_e + s_e * rng.standard_normal(n), excluded=np.zeros(n, dtype=bool),
        saturated=np.zeros(n, dtype=bool))


def write_actuator_bag(path, record: ActuatorRecord, *, saturated=None,
                       t0_ns: int = 1_000_000_000):
    """Write ``record`` as /actuator_state messages of a bag (header stamps t0_ns + t)."""
    from mrfob_tools.bag import BagWriter, encode_messages

    t_ns = t0_ns + np.round(record.t * 1e9).astype(np.int64)
    n = t_ns.size
    fields = {'header.stamp.sec': t_ns // 1_000_000_000,
              'header.stamp.nanosec': t_ns % 1_000_000_000, 'theta': record.theta,
              'theta_dot': record.theta_dot, 'tau_e': record.tau_e, 'tau_m': record.tau_m,
              'saturated': record.saturated if saturated is None else saturated,
              'loop_latency': np.full(n, np.nan)}
    datas = encode_messages('mrfob_interfaces/msg/ActuatorState', n, fields)
    with BagWriter(path, storage='mcap') as w:
        conn = w.add_connection('/actuator_state', 'mrfob_interfaces/msg/ActuatorState')
        for i in range(n):
            w.write(conn, int(t_ns[i]), datas[i])
    return path
