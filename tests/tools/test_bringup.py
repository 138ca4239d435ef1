"""`ros2 run mrfob_tools bringup`: the four nodes and the recorder from one command.

In one composed process (the default) and as one `ros2 run` process each (``--processes
each``): the same ready line, output, stop order and bag.
"""

from __future__ import annotations

import dataclasses
import re
import signal
import subprocess
import threading

from pathlib import Path

from mrfob_tools.analyze import load_run
from mrfob_tools.bag import open_bag
from mrfob_tools.processes import process_tree, signal_group, start_group, stop_groups
import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy', reason='bringup tests need rclpy (run: make test)')
from mrfob_tools.bringup import Bringup, BringupError, node_params  # noqa: E402
from mrfob_interfaces.msg import ActuatorState, ControllerState  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

pytestmark = pytest.mark.ros
NODES = {'actuator', 'environment', 'controller', 'reference'}
PREFIX = re.compile(r'^(\[(all|actuator|environment|controller|reference|recorder)\] |bringup: )')


class _Lines:
    """Collect a process's output lines in a thread; wait for one that matches."""

    def __init__(self, stream) -> None:
        self.lines: list[str] = []
        self._new = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            with self._new:
                self.lines.append(line.rstrip('\n'))
                self._new.notify_all()

    def wait_for(self, pattern: str, timeout: float) -> bool:
        with self._new:
            return self._new.wait_for(lambda: any(re.search(pattern, ln) for ln in self.lines),
                                      timeout=timeout)

    def join(self) -> list[str]:
        self._thread.join(timeout=30)
        return self.lines


def _bringup(*args) -> subprocess.Popen:
    return start_group(['ros2', 'run', 'mrfob_tools', 'bringup', *args], stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True)


def _lockstep_bringup(*args: str) -> list[str]:
    """Run a bringup that ends by itself (exit status 0 within 240 s); return its lines."""
    proc = _bringup(*args)
    out = _Lines(proc.stdout)
    try:
        assert proc.wait(timeout=240) == 0, '\n'.join(out.lines)
    finally:
        stop_groups([proc])
    return out.join()


def _identities(pids) -> set[tuple[int, str]]:
    """(pid, start time) of the live ones of ``pids``: a reused pid is another process."""
    out = set()
    for pid in pids:
        try:
            stat = Path(f'/proc/{pid}/stat').read_text()
        except OSError:
            continue
        out.add((pid, stat.rsplit(')', 1)[1].split()[19]))
    return out


def _endpoints_of(node, processes) -> list[tuple[str, str]]:
    """(topic, GUID) of the mrfob endpoints in ``node``'s graph made by ``processes``."""
    theirs = {pid & 0xFFFF for pid, _ in processes}
    return [(topic, bytes(info.endpoint_gid).hex())
            for topic in ('/controller_state', '/actuator_state', '/environment_state',
                          '/tau_ref', '/tau_m_cmd')
            for info in (*node.get_publishers_info_by_topic(topic),
                         *node.get_subscriptions_info_by_topic(topic))
            if int.from_bytes(bytes(info.endpoint_gid)[4:6], 'little') in theirs]


def _graph_nodes(node) -> set[str]:
    return {name for name, ns in node.get_node_names_and_namespaces() if ns == '/'}


@pytest.mark.serial  # a real-time run counted against 2 kHz
@pytest.mark.parametrize('processes', ['one', 'each'])
def test_realtime_bringup_comes_up_once_prefixes_output_and_stops_on_sigint(ros, tmp_path,
                                                                            processes):
    """Up: all in the graph, one ready line, lines prefixed; SIGINT: all gone, 0, bag closed."""
    bag = tmp_path / 'my_run'
    probe = ros.add(Node('bringup_probe', context=ros.context))
    proc = _bringup('--record', str(bag), '--processes', processes)
    out = _Lines(proc.stdout)
    n = 1 if processes == 'one' else 5
    try:
        assert out.wait_for(r'^bringup: 4 nodes up', timeout=120), '\n'.join(out.lines)
        assert ros.spin_until(lambda: NODES | {'mrfob_recorder'} <= _graph_nodes(probe), 30)
        # Let it run until this probe has seen 1500 of each 2 kHz state (a fixed 2 s gave 954
        # controller states on a slow CI run): the recorder writes them meanwhile.
        seen = {'controller_state': 0, 'actuator_state': 0}
        for topic, cls in (('controller_state', ControllerState),
                           ('actuator_state', ActuatorState)):
            probe.create_subscription(
                cls, topic, lambda _m, t=topic: seen.__setitem__(t, seen[t] + 1),
                QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
        assert ros.spin_until(lambda: min(seen.values()) >= 1500, 60), seen
        started = _identities(process_tree(proc.pid))
        assert _endpoints_of(probe, started)  # while they run, the check finds theirs
        signal_group(proc, signal.SIGINT)
        assert proc.wait(timeout=90) == 0
    finally:
        stop_groups([proc])
    lines = out.join()
    ready = [ln for ln in lines if ln.startswith('bringup: 4 nodes up')]
    assert ready == [f'bringup: 4 nodes up in {n} process{"es" if n > 1 else ""} (realtime, '
                     f'preset validation), recording {bag}; Ctrl-C to stop']
    # Unprefixed: only the outer `ros2 run` wrapper's own note that it forwarded the SIGINT.
    assert {ln for ln in lines if not PREFIX.match(ln)} <= {
        '[ros2run]: Received signal:  Interrupt'}
    for name in NODES:  # each node's own ready line, under its process's name
        process = 'all' if processes == 'one' else name
        assert any(ln.startswith(f'[{process}] ') and f'[{name}]: ready: realtime' in ln
                   for ln in lines), name
    # Nodes first, then the recorder: its summary comes after the stop, with nothing lost.
    recorder = 'all' if processes == 'one' else 'recorder'
    summary = next(i for i, ln in enumerate(lines)
                   if ln.startswith(f'[{recorder}] recorded {bag}'))
    assert summary > lines.index('bringup: stopping the nodes, then the recorder')
    assert lines[-1] == 'bringup: all processes stopped'
    # No process of bringup survives, and the graph holds no endpoint of theirs. Not node
    # names: rmw_dds_common keeps a node whose last ros_discovery_info sample arrives after its
    # participant's goodbye (a ghost 'controller' for a whole minute, no process left; seen
    # even by a new participant). Endpoints go with their participant, and a Fast DDS GUID
    # names its process (bytes 4-5: the pid's low 16 bits, mrfob_control/ros/writers.py).
    left = started & _identities(pid for pid, _ in started)  # of bringup's own processes
    assert not left, left
    observer = ros.add(Node('bringup_observer', context=ros.other_context()))
    assert ros.spin_until(lambda: 'bringup_probe' in _graph_nodes(observer), 30)
    ros.spin_for(3.0)
    assert not _endpoints_of(observer, started), _endpoints_of(observer, started)
    b = open_bag(bag)
    assert not b.recovered  # closed cleanly: metadata.yaml and the MCAP summary are there
    counts = {t.name: t.count for t in b.topics.values()}
    assert counts['/controller_state'] > 1000 and counts['/actuator_state'] > 1000, counts


def test_lockstep_bringup_with_duration_records_the_exact_run_and_ends_itself(tmp_path):
    """Lockstep --duration 0.2 ends by itself, exit 0; the bag holds the offline run exactly."""
    from mrfob_tools.offline.runner import simulate
    from mrfob_tools.offline.scenario import load_scenario

    bag = tmp_path / 'lockstep'
    lines = _lockstep_bringup('--timing', 'lockstep', '--duration', '0.2', '--record', str(bag))
    assert sum(ln.startswith('bringup: 4 nodes up in 1 process (lockstep, preset validation)')
               for ln in lines) == 1
    run = load_run(bag)
    sc = load_scenario('fig7')  # the validation preset is its controller 3
    plant = dataclasses.replace(sc.plant, duration=0.2, coupling='split_extrapolate')
    offline = simulate(plant, sc.controllers[3].params, sc.reference)
    assert run.t.size == offline.t.size == 401
    np.testing.assert_allclose(run.tau_e, offline.tau_e, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.tau_m, offline.tau_m, rtol=0, atol=1e-12)


def test_a_node_that_dies_is_named_with_its_last_lines_and_the_rest_are_stopped():
    """A SIGKILLed controller: watch() names it with its last lines; stop() reaps the rest."""
    lines: list[str] = []
    bringup = Bringup('validation', output=lines.append, processes='each')
    with bringup:
        assert bringup.wait_ready(timeout=120)
        signal_group(bringup.processes['controller'], signal.SIGKILL)
        with pytest.raises(BringupError, match=r'^controller exited on its own \(signal 9\)') \
                as died:
            bringup.watch(lambda: False)
        assert '[controller]: ready: realtime' in str(died.value)
    assert sorted(bringup.exited()) == sorted(NODES)
    assert any(ln.startswith('[actuator] ') for ln in lines)


def test_lockstep_commands_use_the_installed_presets_and_wait_for_the_recorder(tmp_path):
    """Lockstep flags on the right nodes; the actuator waits for 3 subscribers (joint_state: 2)."""
    b = Bringup('validation', timing='lockstep', record=tmp_path / 'bag', duration=1.5,
                processes='each')
    cmds = b.commands()
    assert list(cmds) == ['recorder', 'controller', 'reference', 'environment', 'actuator']
    assert cmds['recorder'][1:] == ['run', 'mrfob_tools', 'record', '-o', str(tmp_path / 'bag'),
                                    '--ros-args', '-p', 'use_sim_time:=true']
    for name in NODES:
        cmd = ' '.join(cmds[name])
        package = 'mrfob_sim' if name in ('actuator', 'environment') else 'mrfob_control'
        assert f'run {package} {name} --ros-args --params-file ' in cmd
        assert f'share/{package}/config/validation.yaml -p timing:=lockstep' in cmd
        assert ('use_sim_time:=true' in cmd) == (name in ('controller', 'reference'))
    assert cmds['actuator'][-6:] == ['-p', 'duration:=1.5', '-p', 'wait_for_subscribers:=3',
                                     '-p', 'start_delay:=0.5']
    two = Bringup('two_joints', timing='lockstep', record=tmp_path / 'bag',
                  processes='each').commands()
    assert two['actuator'][-4:] == ['-p', 'wait_for_subscribers:=2', '-p', 'start_delay:=0.5']
    assert 'timing:=lockstep' not in ' '.join(Bringup('simulation', processes='each')
                                              .commands()['actuator'])
    with pytest.raises(ValueError, match="preset 'fig9' is not installed"):
        Bringup('fig9')


def test_composed_commands_run_the_groups_and_wait_only_for_readers_elsewhere(tmp_path):
    """One process: compose with the recorder, nothing to wait for; a split: the controller's."""
    one = Bringup('validation', timing='lockstep', record=tmp_path / 'bag', duration=1.5)
    assert list(one.commands()) == ['all']
    cmd = one.commands()['all']
    assert cmd[1:8] == ['run', 'mrfob_tools', 'compose', 'controller', 'reference',
                        'environment', 'actuator']
    assert cmd[8:10] == ['--record', str(tmp_path / 'bag')]
    assert 'timing:=lockstep' in cmd and 'wait_for_subscribers' not in ' '.join(cmd)
    split = Bringup('validation', timing='lockstep', record=tmp_path / 'bag',
                    processes='actuator,environment,reference,recorder/controller')
    cmds = split.commands()
    assert list(cmds) == ['controller', 'actuator+environment+reference+recorder']
    params = cmds['actuator+environment+reference+recorder'][-1]
    text = Path(params).read_text()
    # The controller is elsewhere: its subscription (and the recorder's, in this process).
    assert 'actuator:\n  ros__parameters:\n    wait_for_subscribers: 2\n' in text
    split.stop()  # removes its parameter file
    assert not Path(params).exists()
    for bad, why in (('actuator,environment', 'controller, reference, recorder in no process'),
                     ('actuator/actuator,environment,controller,reference,recorder', 'twice'),
                     ('actuator,environment,controller,reference,robot', 'unknown member')):
        with pytest.raises(ValueError, match=why):
            Bringup('validation', record=tmp_path / 'bag', processes=bad)


def test_param_sets_one_nodes_parameter_in_either_layout(tmp_path):
    """--param actuator:command_timeout:=0.05: after the preset's, for that node only."""
    args = node_params(['actuator:command_timeout:=0.05', 'controller:trigger:=timer'], NODES)
    assert args == {'actuator': ['-p', 'command_timeout:=0.05'],
                    'controller': ['-p', 'trigger:=timer']}
    each = Bringup('validation', processes='each', node_args=args).commands()
    assert each['actuator'][-2:] == ['-p', 'command_timeout:=0.05']
    assert 'command_timeout' not in ' '.join(each['environment'] + each['controller'])
    one = Bringup('validation', node_args=args)
    params = Path(one.commands()['all'][-1]).read_text()
    assert params == ('controller:\n  ros__parameters:\n    trigger: timer\n'
                      'actuator:\n  ros__parameters:\n    command_timeout: 0.05\n')
    one.stop()
    for bad, why in (('command_timeout:=0.05', 'is not NODE:NAME:=VALUE'),
                     ('actuator:command_timeout=0.05', 'is not NODE:NAME:=VALUE'),
                     ('robot:command_timeout:=0.05', "no node 'robot' in this preset")):
        with pytest.raises(ValueError, match=why):
            node_params([bad], NODES)
    run = subprocess.run(['ros2', 'run', 'mrfob_tools', 'bringup', '--param', 'robot:x:=1'],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2  # (ros2 run says so on stdout, as ros2cli's does)
    assert run.stderr.strip().splitlines() == [
        "bringup: error: --param 'robot:x:=1': no node 'robot' in this preset (controller, "
        'reference, environment, actuator)'], run.stderr


def test_the_arm_preset_brings_up_its_own_nodes(tmp_path):
    """--preset arm: the arm, its outer loop and the controller; the arm last, waiting for both.

    Its nodes come from the preset's sections; the one-joint nodes are no member of it.
    """
    each = Bringup('arm', timing='lockstep', record=tmp_path / 'bag', duration=0.5,
                   processes='each')
    assert each.node_names == ['controller', 'outer_loop', 'arm']
    cmds = each.commands()
    assert list(cmds) == ['recorder', 'controller', 'outer_loop', 'arm']
    assert ' run mrfob_sim outer_loop --ros-args --params-file ' in ' '.join(cmds['outer_loop'])
    assert 'share/mrfob_sim/config/arm.yaml -p timing:=lockstep -p use_sim_time:=true' in \
        ' '.join(cmds['outer_loop'])
    assert cmds['arm'][-6:] == ['-p', 'duration:=0.5', '-p', 'wait_for_subscribers:=3',
                                '-p', 'start_delay:=0.5']
    one = Bringup('arm', timing='lockstep', record=tmp_path / 'bag', duration=0.5)
    assert one.commands()['all'][1:7] == ['run', 'mrfob_tools', 'compose', 'controller',
                                          'outer_loop', 'arm']
    assert one.ready_line().startswith('bringup: 3 nodes up in 1 process (lockstep, preset arm)')
    with pytest.raises(ValueError, match="unknown member 'actuator'"):
        Bringup('arm', processes='actuator,controller,outer_loop,arm')


def test_lockstep_bringup_of_the_arm_records_the_offline_run(tmp_path):
    """A lockstep `bringup --preset arm --duration 0.2`: the bag equals run_arm exactly."""
    from mrfob_tools.arm.nodes import read_arm_bag
    from mrfob_tools.arm.protocol import ArmProtocol, default_controllers
    from mrfob_tools.arm.runner import run_arm

    bag = tmp_path / 'arm'
    lines = _lockstep_bringup('--preset', 'arm', '--timing', 'lockstep', '--duration', '0.2',
                              '--record', str(bag))
    assert sum(ln.startswith('bringup: 3 nodes up in 1 process (lockstep, preset arm)')
               for ln in lines) == 1
    protocol = ArmProtocol()
    got = read_arm_bag(bag, protocol)
    want = run_arm(protocol, default_controllers(protocol.arm)[4], duration=0.2)
    assert got.t.size == want.t.size == 400
    np.testing.assert_array_equal(got.tau_s, want.tau_s)
    np.testing.assert_array_equal(got.tau_m, want.tau_m)
    np.testing.assert_array_equal(got.q, want.q)
