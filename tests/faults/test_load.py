"""Load: two CPU hogs (bounded busy loops, killed afterwards) beside a run of the nodes.

Lockstep: the result is bit-identical to an idle run (simulation time does not care about
wall time). Realtime: the loop may degrade (lower tick rate, late or missing messages, which
the nodes flag: command_timeout, stale_input, environment_lost), but no torque beyond the
limit and no NaN is ever commanded or applied. The degradation counters are printed (-s).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time

from fault_helpers import CpuHogs
from mrfob_interfaces.msg import ActuatorState, ControllerState
from mrfob_control.ros.timing import ns_from_stamp, state_qos
from mrfob_tools.stack import run_stack
import numpy as np
import pytest
from short_scenarios import compressed_fig7
from rclpy.node import Node

pytestmark = pytest.mark.serial  # its own CPU hogs and real-time figures: alone on the machine

TAU_MAX = 1.0  # N m: low, so that the limit is reached by the square wave's steps


@pytest.fixture(scope='module')
def scenario():
    return compressed_fig7(0.3, switch_at=0.15, frequency=5.0, amplitude=0.5)


def test_lockstep_under_two_cpu_hogs_is_bit_identical_to_idle(scenario):
    """With two busy loops on the two cores every signal equals the idle run bit for bit."""
    spec = scenario.controllers[3]
    idle = run_stack(scenario, spec, timeout=120.0)
    with CpuHogs(2, seconds=120.0) as hogs:
        before, own0 = hogs.cpu_seconds(), _own_cpu()
        loaded = run_stack(scenario, spec, timeout=120.0)
        own = _own_cpu() - own0
        cpu = [b - a for a, b in zip(before, hogs.cpu_seconds(), strict=True)]
    print(f'\nlockstep under load: real-time factor {idle.real_time_factor:.2f} idle, '
          f'{loaded.real_time_factor:.2f} with 2 hogs (hog CPU {cpu[0]:.2f} s, {cpu[1]:.2f} s '
          f"beside the run's {own:.2f} s)")
    # The hogs competed with the run: together they had at least half the CPU time it had
    # (about twice that when the machine is ours: two hogs and one busy process on two
    # cores). Relative, because a shared host can slow every process of this machine alike.
    assert sum(cpu) > 0.5 * own and min(cpu) > 0.0, (cpu, own)
    assert len(idle.t) == len(loaded.t) == round(0.3 * 2000) + 1
    for name in ('t', 'tau_ref', 'tau_e', 'tau_err', 'tau_m', 'u', 'tau_frc_hat', 'theta_dot',
                 'E_frc'):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(idle, name),
                                      err_msg=name)


def _own_cpu() -> float:
    """CPU time [s] of this process so far (the nodes of run_stack run in its threads)."""
    t = os.times()
    return t.user + t.system


class _Watch(Node):
    """Count ticks, flags, saturations and limit or NaN violations (O(1) memory)."""

    def __init__(self, context):
        super().__init__('load_watch', context=context)
        qos = state_qos('realtime')
        self.c = dict.fromkeys(('act', 'ctl', 'command_timeout', 'environment_lost',
                                'stale_input', 'ctl_env_lost', 'saturated', 'over_limit',
                                'nan', 'flag_not_zero'), 0)
        self.max_gap = 0.0
        self._last_ns = None
        self.max_tau = 0.0
        self.create_subscription(ActuatorState, 'actuator_state', self._on_act, qos)
        self.create_subscription(ControllerState, 'controller_state', self._on_ctl, qos)

    def _check(self, tau):
        if not math.isfinite(tau):
            self.c['nan'] += 1
        elif abs(tau) > TAU_MAX:
            self.c['over_limit'] += 1
        else:
            self.max_tau = max(self.max_tau, abs(tau))

    def _on_act(self, m):
        self.c['act'] += 1
        self.c['command_timeout'] += m.command_timeout
        self.c['environment_lost'] += m.environment_lost
        self.c['saturated'] += m.saturated
        self.c['flag_not_zero'] += (m.command_timeout or m.environment_lost) and m.tau_m != 0.0
        self._check(m.tau_m)
        ns = ns_from_stamp(m.header.stamp)
        if self._last_ns is not None:
            self.max_gap = max(self.max_gap, (ns - self._last_ns) * 1e-9)
        self._last_ns = ns

    def _on_ctl(self, m):
        self.c['ctl'] += 1
        self.c['stale_input'] += m.stale_input
        self.c['ctl_env_lost'] += m.environment_lost
        self.c['flag_not_zero'] += (m.stale_input or m.environment_lost) and m.tau_m != 0.0
        self._check(m.tau_m)
        self.c['saturated'] += m.saturated


def _realtime(scenario, seconds, hogs: int):
    spec = dataclasses.replace(scenario.controllers[3], params=dataclasses.replace(
        scenario.controllers[3].params, tau_max=TAU_MAX))
    sc = dataclasses.replace(scenario, plant=dataclasses.replace(
        scenario.plant, actuator=dataclasses.replace(scenario.plant.actuator,
                                                     tau_max=TAU_MAX)))
    watches = []

    def extra(context):
        watches.append(_Watch(context))
        return watches

    if hogs:
        with CpuHogs(hogs, seconds=60.0) as h:
            t0 = time.monotonic()
            run_stack(sc, spec, timing='realtime', duration=seconds, collect=False,
                      extra_nodes=extra)
            wall = time.monotonic() - t0
            cpu = h.cpu_seconds()
    else:
        t0 = time.monotonic()
        run_stack(sc, spec, timing='realtime', duration=seconds, collect=False,
                  extra_nodes=extra)
        wall, cpu = time.monotonic() - t0, []
    return watches[0], wall, cpu


def test_realtime_under_two_cpu_hogs_degrades_visibly_but_stays_within_the_limit(scenario):
    """Realtime, idle and loaded: |tau_m| <= tau_max, finite, 0 N m when flagged; counts shown."""
    rows = {}
    for label, hogs in (('idle', 0), ('2 hogs', 2)):
        w, wall, cpu = _realtime(scenario, 2.0, hogs)
        rows[label] = w
        rate = w.c['act'] / wall
        print(f'\nrealtime {label}: actuator_state {rate:.0f} /s of 2000 (max gap '
              f'{w.max_gap * 1e3:.1f} ms), controller_state {w.c["ctl"] / wall:.0f} /s; '
              f'command_timeout {w.c["command_timeout"]}, environment_lost '
              f'{w.c["environment_lost"]}, stale_input {w.c["stale_input"]}, saturated '
              f'{w.c["saturated"]}; |tau_m| max {w.max_tau:.3f} N m (limit {TAU_MAX}), '
              f'over limit {w.c["over_limit"]}, NaN {w.c["nan"]}'
              + (f'; hog CPU {cpu[0]:.1f} s, {cpu[1]:.1f} s' if cpu else ''))
        assert w.c['act'] > 100 and w.c['ctl'] > 100
        assert w.c['over_limit'] == 0 and w.c['nan'] == 0
        assert w.max_tau <= TAU_MAX
        assert w.c['saturated'] > 0  # the limit was reached (flagged), never exceeded
    # Degradation is reported, not asserted against the idle run: other jobs share this
    # machine, so the "idle" run may be the slower one. What must hold in both is above, and
    # that every flagged sample applied or commanded 0 N m (checked in the watch).
    assert all(w.c['flag_not_zero'] == 0 for w in rows.values())
