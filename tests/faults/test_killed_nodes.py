"""SIGKILL of the environment, the controller and the recorder, in turn, during a recorded run.

All nodes run as separate `ros2 run` processes (realtime, 500 Hz, so that five processes fit
on a shared 2-core machine): environment, reference, controller, actuator and the recorder.
One run (module fixture) kills the environment, then the controller, then the recorder; the
tests check what the survivors did at each kill and that the bag is readable up to the last
one (the analysis recovers it).
"""

from __future__ import annotations

import os
import re
import subprocess
import time

from mrfob_interfaces.msg import ActuatorState, ControllerState
from mrfob_control.ros.timing import state_qos
from mrfob_tools.bag import decode_messages, open_bag, read_raw
import pytest
from fault_helpers import Processes, ros2
from ros_harness import RosHarness

pytestmark = pytest.mark.serial  # real-time runs whose nodes are killed mid-run

RATE = 500.0  # Hz
COMMAND_TIMEOUT = 0.05  # s: best effort across processes loses some messages
ENV_TIMEOUT = 0.1  # s
# After a peer is SIGKILLed, Fast DDS's shared-memory transport can block the survivors'
# next sends to it for its port health check (1 s by default): measured 1005 ms in about a
# third of the runs on this machine, otherwise 50-175 ms, and once (CI, after the rest of
# the fault suite) 3054 ms, as if three ports were checked in turn. The bounds allow three.
DDS_DEAD_PEER_STALL = 3.0  # s
QOS = state_qos('realtime')
AS = 'mrfob_interfaces/msg/ActuatorState'


def _window(msgs, t0, t1):
    return [m for t, m in msgs if t0 <= t < t1]


@pytest.fixture(scope='module')
def killed_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('killed')
    procs = Processes(tmp)
    ros = RosHarness()
    obs = {'bag': tmp / 'bag', 'tmp': tmp, 'procs': procs}
    rate = ['-p', f'rate_hz:={RATE}']
    try:
        procs.start('recorder', 'mrfob_tools', 'record', '-o', str(obs['bag']))
        procs.start('environment', 'mrfob_sim', 'environment', '--ros-args', *rate)
        procs.start('reference', 'mrfob_control', 'reference', '--ros-args', '-p',
                    'profile:=square', '-p', 'offset:=0.6', '-p', 'amplitude:=0.2', '-p',
                    'frequency:=1.0', '-p', 'rate_hz:=100.0')
        procs.start('controller', 'mrfob_control', 'controller', '--ros-args', *rate)
        procs.start('actuator', 'mrfob_sim', 'actuator', '--ros-args', *rate, '-p',
                    f'command_timeout:={COMMAND_TIMEOUT}', '-p',
                    f'environment_timeout:={ENV_TIMEOUT}')
        act = obs['act'] = ros.probe('actuator_state', ActuatorState, QOS)
        ctl = obs['ctl'] = ros.probe('controller_state', ControllerState, QOS)

        def running():
            return (sum(not m.stale_input and m.tau_m != 0.0 for _, m in ctl) > 200
                    and 'recording /controller_state' in procs.log('recorder')
                    and 'recording /actuator_state' in procs.log('recorder'))

        assert ros.spin_until(running, timeout=90.0), {n: procs.log(n)[-500:]
                                                       for n in procs.procs}
        ros.spin_for(1.0)
        for name, flag in (('environment', 'environment_lost'),
                           ('controller', 'command_timeout')):
            t_kill = obs[f't_{name}'] = procs.kill(name)
            # Keep spinning while the process is reaped: the probes timestamp on reception,
            # so a blocking wait here would add its own duration to the measured delay.
            ros.spin_until(lambda n=name: procs.procs[n].poll() is not None, timeout=20.0)
            obs[f'rc_{name}'] = procs.wait(name)
            ok = ros.spin_until(lambda f=flag, t0=t_kill: any(
                t > t0 and getattr(m, f) for t, m in act), timeout=10.0)
            obs[f'flag_{name}'] = next((t for t, m in act if t > t_kill
                                        and getattr(m, flag)), None) if ok else None
            ros.spin_for(0.6 + DDS_DEAD_PEER_STALL)
        obs['t_recorder'] = procs.kill('recorder')
        obs['wall_recorder_ns'] = time.time_ns()
        ros.spin_until(lambda: procs.procs['recorder'].poll() is not None, timeout=20.0)
        obs['rc_recorder'] = procs.wait('recorder')
        ros.spin_for(0.5 + DDS_DEAD_PEER_STALL)
        obs['t_end'] = time.monotonic()
        yield obs
    finally:
        procs.stop_all()
        ros.close()


def _assert_flagged_in_time(r, killed: str, flag: str, timeout_name: str, timeout: float):
    """Assert the actuator flagged ``flag`` within ``timeout`` [s] of the kill (+ DDS stalls)."""
    assert r[f'flag_{killed}'] is not None
    delay_ms = (r[f'flag_{killed}'] - r[f't_{killed}']) * 1e3
    print(f'\n{killed} SIGKILL: actuator flags {flag}, 0 N m, after {delay_ms:.0f} ms '
          f'({timeout_name} {timeout * 1e3:g} ms)')
    assert delay_ms < (timeout + DDS_DEAD_PEER_STALL) * 1e3 + 500.0


def test_environment_killed_survivors_flag_it_and_stay_bounded(killed_run):
    """Environment SIGKILL: both survivors flag environment_lost at 0 N m and keep going."""
    r = killed_run
    t1 = r['t_controller']
    _assert_flagged_in_time(r, 'environment', 'environment_lost', 'environment_timeout',
                            ENV_TIMEOUT)
    settled = r['flag_environment'] + 0.1 + DDS_DEAD_PEER_STALL  # survivors may stall first
    act = _window(r['act'], settled, t1)
    ctl = _window(r['ctl'], settled, t1)
    span = t1 - settled
    assert len(act) > 0.2 * RATE * span and len(ctl) > 0.2 * RATE * span  # still publishing
    assert all(m.environment_lost and m.tau_m == 0.0 for m in act)
    assert all(m.environment_lost and m.tau_m == 0.0 for m in ctl)
    assert all(abs(m.tau_e) < 5.0 and abs(m.theta) < 1.0 for m in act)


def test_controller_killed_actuator_applies_zero_torque_and_keeps_running(killed_run):
    """Controller SIGKILL: the actuator flags command_timeout at 0 N m in time, keeps going."""
    r = killed_run
    t0, t1 = r['t_controller'], r['t_recorder']
    _assert_flagged_in_time(r, 'controller', 'command_timeout', 'command_timeout',
                            COMMAND_TIMEOUT)
    t_settled = r['flag_controller'] + 0.01 + DDS_DEAD_PEER_STALL
    act = _window(r['act'], t_settled, t1)
    assert len(act) > 0.2 * RATE * (t1 - t_settled)
    assert all(m.command_timeout and m.tau_m == 0.0 for m in act)
    assert not _window(r['ctl'], t0 + 0.1, t1)  # the controller is gone


def test_recorder_killed_bag_is_recovered_up_to_the_kill(killed_run):
    """Recorder SIGKILL: the actuator goes on; the bag is recovered up to the kill, analysed."""
    r = killed_run
    assert len(_window(r['act'], r['t_recorder'] + 0.05, r['t_end'])) > 0.2 * RATE * 0.3
    bag = r['bag']
    assert not (bag / 'metadata.yaml').exists()
    b = open_bag(bag)
    assert b.recovered
    raw = read_raw(b, ['/actuator_state'])['/actuator_state']
    states = decode_messages(raw.data, AS, b.typestore)
    lag = (r['wall_recorder_ns'] - int(raw.log_time.max())) * 1e-9
    print(f'\nrecorder SIGKILL: {b.message_count} messages recovered, the last one '
          f'{lag * 1e3:.0f} ms before the kill')
    assert lag < 1.2  # the last chunk: at most CHUNK_AGE 0.5 s + one 0.5 s flush period
    assert states['environment_lost'].any() and states['command_timeout'].any()
    out = r['tmp'] / 'analysis'
    proc = subprocess.run([ros2(), 'run', 'mrfob_tools', 'analyze', str(bag), '--out', str(out),
                           '--quiet', '--no-figures'], capture_output=True, text=True,
                          timeout=120, env={**os.environ})
    assert proc.returncode == 0, proc.stderr
    assert re.search(r'recovered \d+ messages', proc.stdout)
    assert (out / 'metrics.json').is_file() and (out / 'signals.csv').is_file()
