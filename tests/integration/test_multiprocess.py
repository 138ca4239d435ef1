"""The four nodes as separate `ros2 run` processes, configured by the installed presets.

Lockstep across processes must give the same numbers as in one process and offline (that the
presets say what the scenarios say is tests/tools/test_presets.py).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import time

from ament_index_python.packages import get_package_share_directory
from mrfob_interfaces.msg import ControllerState
from mrfob_control.ros.timing import ns_from_stamp, state_qos
from mrfob_tools.offline.runner import simulate
from mrfob_tools.offline.scenario import load_scenario
from mrfob_tools.processes import start_group, stop_groups
import numpy as np
from rclpy.node import Node
import yaml

DURATION = 0.5  # s of simulation time


def _preset(package, name):
    path = os.path.join(get_package_share_directory(package), 'config', f'{name}.yaml')
    with open(path, encoding='utf-8') as f:
        return path, yaml.safe_load(f)


def test_lockstep_across_processes_matches_offline(ros):
    """ros2 run of all four nodes in lockstep reproduces the offline split run exactly."""
    sim_preset, _ = _preset('mrfob_sim', 'validation')
    ctl_preset, _ = _preset('mrfob_control', 'validation')
    lockstep = ['-p', 'timing:=lockstep']
    sim_time = ['-p', 'use_sim_time:=true']
    commands = [
        ['mrfob_control', 'controller', '--params-file', ctl_preset, *lockstep, *sim_time],
        ['mrfob_control', 'reference', '--params-file', ctl_preset, *lockstep, *sim_time],
        ['mrfob_sim', 'environment', '--params-file', sim_preset, *lockstep],
        # A long lockstep_timeout: this test is about exactness, and DDS can stall a process
        # for about a second per dead peer left by earlier tests (the fault suite tests the
        # timeout itself).
        ['mrfob_sim', 'actuator', '--params-file', sim_preset, *lockstep,
         '-p', f'duration:={DURATION}', '-p', 'lockstep_timeout:=30.0'],
    ]
    n_ticks = round(DURATION * 2000) + 1
    probe = ros.add(Node('multiprocess_probe', context=ros.context))
    rows = {}
    # Room for every tick: the nodes run in their own processes, as fast as they can, and a
    # probe spun at nice 19 beside them fell behind its depth of 100 (saw 285 of 1001 ticks).
    qos = state_qos('lockstep')
    qos.depth = 2 * n_ticks
    probe.create_subscription(
        ControllerState, 'controller_state',
        lambda m: rows.setdefault(ns_from_stamp(m.header.stamp), (m.tau_e, m.tau_m)), qos)
    processes = []
    try:
        for pkg, exe, *args in commands:
            if exe == 'actuator':
                # The actuator starts the run: first the probe must have found the
                # controller's publisher, or on a busy machine it sees only the last ticks
                # (15 of 1001 once in the full suite).
                assert ros.spin_until(lambda: probe.count_publishers('controller_state') >= 1,
                                      timeout=60.0), 'the probe found no controller_state'
            processes.append(start_group(['ros2', 'run', pkg, exe, '--ros-args', *args],
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            time.sleep(0.2)
        final_ns = round(DURATION * 1e9)
        assert ros.spin_until(lambda: final_ns in rows, timeout=120.0), (
            f'{len(rows)} of {n_ticks} ticks received')
    finally:
        stop_groups(processes)
    sc = load_scenario('fig7')
    plant = dataclasses.replace(sc.plant, duration=DURATION, coupling='split_extrapolate')
    offline = simulate(plant, sc.controllers[3].params, sc.reference)
    ks = np.array(sorted(rows)) // 500_000
    # The probe may join after the first ticks; every tick it did see must match exactly.
    assert len(ks) >= n_ticks // 2 and ks[-1] == n_ticks - 1
    got = np.array([rows[k * 500_000] for k in ks])
    np.testing.assert_allclose(got[:, 0], offline.tau_e[ks], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], offline.tau_m[ks], rtol=0, atol=1e-12)
    assert np.max(np.abs(offline.tau_m[ks])) < 50.0  # no node torque limit was reached
