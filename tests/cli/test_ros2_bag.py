"""``ros2 bag info|record|play`` on bags written in the test, live recorders and probes.

Expected texts are rosbag2 0.26 (Jazzy) layouts (format_bag_metadata.cpp, ros2bag/verb/*.py)
filled with what the test wrote; times are printed in UTC (``TZ=UTC``).
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import sys

import numpy as np
import pytest

from .conftest import running_reference, start_ros2, stop
from .helpers import run_beside, run_ros2, wait_until

bag_tools = pytest.importorskip('mrfob_tools.bag', reason='needs the built workspace')

N = 150  # controller ticks of the synthetic run, at 100 Hz from t0 = 1 s
EVENTS = [(0.2, '/controller', {'J_r': 0.2}), (1.0, '/controller', {'f_r': 0.5})]
CS, ES = '/controller_state', '/environment_state'


def _write_run(path: Path, storage: str = 'mcap') -> Path:
    t = np.arange(N) / 100.0
    return bag_tools.write_run_bag(
        path, t, {'tick': np.arange(N), 'tau_ref': 0.01 * np.arange(N), 'mode': 'mrfob'},
        environment={'tau_e': np.linspace(0.0, 1.0, N)}, parameter_events=EVENTS,
        storage=storage)


@pytest.fixture
def utc_env(cli_env):
    """Return the ``ros2`` environment with local time = UTC."""
    return {**cli_env, 'TZ': 'UTC'}


def _size(path: Path) -> str:
    size = sum(p.stat().st_size for p in path.iterdir())
    return f'{size} B' if size < 1024 else f'{size / 1024:.1f} KiB'


def _counts(path: Path) -> dict[str, int]:
    return {name: topic.count for name, topic in bag_tools.open_bag(path).topics.items()}


# --------------------------------------------------------------------------- info


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_info_prints_rosbag2_layout_with_the_written_counts(tmp_path, ros2_exe, utc_env,
                                                             storage):
    """150 + 150 + 2 messages written from t = 1 s to 2.49 s: rosbag2's summary, line by line."""
    bag = _write_run(tmp_path / 'run', storage)
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(bag))
    assert (result.returncode, result.stderr) == (0, '')
    suffix = 'mcap' if storage == 'mcap' else 'db3'
    assert result.stdout == (
        '\n'
        f'Files:             run_0.{suffix}\n'
        f'Bag size:          {_size(bag)}\n'
        f'Storage id:        {storage}\n'
        'ROS Distro:        jazzy\n'
        'Duration:          1.490000000s\n'
        'Start:             Jan  1 1970 00:00:01.000000000 (1.000000000)\n'
        'End:               Jan  1 1970 00:00:02.490000000 (2.490000000)\n'
        f'Messages:          {2 * N + 2}\n'
        'Topic information: Topic: /controller_state | Type: '
        f'mrfob_interfaces/msg/ControllerState | Count: {N} | Serialization Format: cdr\n'
        '                   Topic: /environment_state | Type: '
        f'mrfob_interfaces/msg/EnvironmentState | Count: {N} | Serialization Format: cdr\n'
        '                   Topic: /parameter_events | Type: '
        'rcl_interfaces/msg/ParameterEvent | Count: 2 | Serialization Format: cdr\n'
        'Service:           0\n'
        'Service information: \n')
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(bag), '-t')
    assert result.stdout == f'{CS}\n{ES}\n/parameter_events\n'


def test_info_of_a_bag_whose_recorder_was_killed(tmp_path, ros2_exe, utc_env):
    """Without metadata.yaml the counts come from the complete messages (rosbag2 refuses)."""
    bag = _write_run(tmp_path / 'killed')
    (bag / 'metadata.yaml').unlink()
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(bag))
    assert result.returncode == 0
    assert f'Topic: {CS} | Type: mrfob_interfaces/msg/ControllerState | Count: {N} |' \
        in result.stdout
    assert 'Duration:          1.490000000s\n' in result.stdout
    assert 'ROS Distro:        unknown\n' in result.stdout


def test_info_errors(tmp_path, ros2_exe, utc_env):
    """A missing path is a usage error (status 2); a directory that is no bag fails with 1."""
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(tmp_path / 'nothing'))
    assert result.returncode == 2
    assert result.stderr.endswith(
        f"ros2 bag info: error: argument bag_path: Bag path '{tmp_path / 'nothing'}' "
        'does not exist!\n')
    (tmp_path / 'empty').mkdir()
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(tmp_path / 'empty'))
    assert (result.returncode, result.stdout) == (1, '')
    assert result.stderr.startswith('[ERROR] [ros2bag]: ')
    assert 'is not a bag' in result.stderr and result.stderr.count('\n') == 1


def test_bag_verbs_say_when_mrfob_tools_is_missing(tmp_path, monkeypatch):
    """The stand-in imports mrfob_tools only in the bag verbs, failing with one clear line."""
    from ros2_pip.cli import main

    bag = _write_run(tmp_path / 'run')
    for name in [m for m in sys.modules if m == 'mrfob_tools' or m.startswith('mrfob_tools.')]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, 'mrfob_tools', None)  # import fails as if not installed
    rc = main(['bag', 'info', str(bag)])
    assert isinstance(rc, str)
    assert rc.startswith('ros2 bag needs the mrfob_tools package of the mrfob workspace')
    assert '\n' not in rc


# --------------------------------------------------------------------------- record


@pytest.fixture(scope='module')
def reference(ros2_exe, cli_env):
    """Run a reference node publishing a constant tau_ref (at its heartbeat)."""
    yield from running_reference(ros2_exe, cli_env, 'offset:=0.5')


def test_record_writes_what_info_counts(tmp_path, ros2_exe, cli_env, reference):
    """`bag record --topics /tau_ref` for ~2 s: info's count = the recorder's written count."""
    out = tmp_path / 'rec'
    process = start_ros2(ros2_exe, cli_env, 'bag', 'record', '-o', str(out), '--topics',
                         '/tau_ref')
    assert wait_until(lambda: process.poll() is not None or (
        (out / 'rec_0.mcap').exists() and (out / 'rec_0.mcap').stat().st_size > 2000),
        timeout=30.0)
    rc, stdout, stderr = stop(process, signal.SIGINT)
    assert rc == 0, stderr
    assert f'recording to {out} (Ctrl-C to stop)\n' in stdout
    assert 'recording /tau_ref [mrfob_interfaces/msg/TorqueReference] (reliable)' in stderr
    written = int(stdout.split('/tau_ref [mrfob_interfaces/msg/TorqueReference]: ')[1]
                  .split('written ')[1].split(',')[0])
    assert written > 20  # more than 1 s at the 20 Hz heartbeat
    result = run_ros2(ros2_exe, cli_env, 'bag', 'info', str(out))
    assert (f'Topic: /tau_ref | Type: mrfob_interfaces/msg/TorqueReference | Count: {written} '
            '| Serialization Format: cdr\n') in result.stdout
    assert _counts(out) == {'/tau_ref': written}


def test_record_all_split_by_duration(tmp_path, ros2_exe, cli_env, reference):
    """-a records /tau_ref and /parameter_events, nothing hidden; -d 1 splits every second."""
    out = tmp_path / 'all'
    process = start_ros2(ros2_exe, cli_env, 'bag', 'record', '-a', '-d', '1', '-o', str(out),
                         '--node-name', 'cli_recorder')
    assert wait_until(lambda: process.poll() is not None or (out / 'all_2.mcap').exists(),
                      timeout=60.0)
    rc, stdout, stderr = stop(process, signal.SIGINT)
    assert rc == 0, stderr
    assert '[cli_recorder]: recording /tau_ref [mrfob_interfaces/msg/TorqueReference]' in stderr
    counts = _counts(out)
    assert {'/tau_ref', '/parameter_events'} <= set(counts)
    assert not any(part.startswith('_') for name in counts for part in name.split('/'))
    result = run_ros2(ros2_exe, cli_env, 'bag', 'info', str(out))
    files = sorted(p.name for p in out.glob('*.mcap'))
    assert len(files) >= 3
    assert result.stdout.startswith(
        '\nFiles:             all_0.mcap\n                   all_1.mcap\n')


def test_record_errors(tmp_path, ros2_exe, cli_env):
    """No topic option, or an existing output folder: rosbag2's error line, exit status 1."""
    result = run_ros2(ros2_exe, cli_env, 'bag', 'record', '-o', str(tmp_path / 'x'))
    assert (result.returncode, result.stderr) == (
        1, '[ERROR] [ros2bag]: Need to specify at least one option out of --all, '
           '--all-topics or --topics\n')
    result = run_ros2(ros2_exe, cli_env, 'bag', 'record', '-o', str(tmp_path), '-a')
    assert (result.returncode, result.stderr) == (
        1, f"[ERROR] [ros2bag]: Output folder '{tmp_path}' already exists.\n")
    assert not (tmp_path / 'x').exists()


# --------------------------------------------------------------------------- play


@pytest.mark.serial  # the recorded span at --rate 2, in wall time
def test_play_into_a_second_recorder_reproduces_the_counts(tmp_path, ros2_exe, cli_env):
    """A played bag recorded again: the same 150 + 150 messages and both /controller events."""
    original = _write_run(tmp_path / 'original')
    copy = tmp_path / 'copy'
    recorder = start_ros2(ros2_exe, cli_env, 'bag', 'record', '-o', str(copy), CS, ES,
                          '/parameter_events')
    try:
        result = run_ros2(ros2_exe, cli_env, 'bag', 'play', str(original), '--rate', '2',
                          '--wait-matching-subscriptions', '1', '--wait-for-all-acked', '10000',
                          timeout=90.0)
        assert (result.returncode, result.stdout) == (0, '')
        assert 'Timed out' not in result.stderr
    finally:
        rc, out, err = stop(recorder, signal.SIGINT)
    assert rc == 0, err
    bag = bag_tools.open_bag(copy)
    counts = {name: topic.count for name, topic in bag.topics.items()}
    assert (counts[CS], counts[ES]) == (N, N)
    raw = bag_tools.read_raw(bag)
    events = [bag.deserialize(d, 'rcl_interfaces/msg/ParameterEvent')
              for d in raw['/parameter_events'].data]
    assert [e.changed_parameters[0].name for e in events if e.node == '/controller'] == [
        'J_r', 'f_r']
    ticks = bag_tools.decode_messages(raw[CS].data, 'mrfob_interfaces/msg/ControllerState',
                                      bag.typestore)['tick']
    assert ticks.tolist() == list(range(N))  # raw bytes, in order
    span = (raw[CS].log_time[-1] - raw[CS].log_time[0]) * 1e-9
    assert abs(span - 1.49 / 2) < 0.25, span  # the recorded timing at rate 2


@pytest.mark.serial  # --clock 50: clock messages counted over wall time
def test_play_topics_filter_and_clock(ros, tmp_path, ros2_exe, cli_env):
    """--topics plays only /controller_state; --clock 50 publishes bag time at about 50 Hz."""
    from mrfob_interfaces.msg import ControllerState, EnvironmentState
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    bag = _write_run(tmp_path / 'run')
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    states = ros.probe(CS, ControllerState, reliable)
    environment = ros.probe(ES, EnvironmentState, reliable)
    clock = ros.probe('/clock', Clock, QoSProfile(depth=1000,
                                                  reliability=ReliabilityPolicy.BEST_EFFORT))
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'bag', 'play', str(bag), '--topics', CS,
                              '--clock', '50', '--wait-matching-subscriptions', '1',
                              '--wait-for-all-acked', '10000', timeout=60.0)
    assert rc == 0, err
    assert ros.spin_until(lambda: len(states) >= N, timeout=10.0)
    ros.spin_for(0.3)
    assert [m.tick for _, m in states] == list(range(N))
    assert environment == []
    clock_ns = [m.clock.sec * 10**9 + m.clock.nanosec for _, m in clock]
    assert 0.5 * 50 * 1.49 <= len(clock_ns) <= 1.5 * 50 * 1.49 + 2
    assert clock_ns == sorted(clock_ns)
    assert 1_000_000_000 <= clock_ns[0] and clock_ns[-1] <= 2_600_000_000


@pytest.mark.serial  # a real-time rate
def test_player_loops_at_the_recorded_rate(ros, tmp_path):
    """In-process BagPlayer with loop: a second pass starts; rate 3 plays 1.49 s in ~0.5 s."""
    from mrfob_interfaces.msg import ControllerState
    from mrfob_tools.bag.player import BagPlayer, PlayOptions
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    bag = bag_tools.open_bag(_write_run(tmp_path / 'run'))
    received = ros.probe(CS, ControllerState,
                         QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    node = ros.add(Node('player_under_test', context=ros.context))
    player = BagPlayer(node, bag, PlayOptions(rate=3.0, topics=(CS,), loop=True,
                                              wait_matching=1))

    def stop() -> bool:  # the player calls it while it waits: the probe is served meanwhile
        for _ in range(10):
            ros.executor.spin_once(timeout_sec=0.0)
        return len(received) >= N + 10

    result = player.play(stop)
    assert result.passes >= 1 and result.published[CS] >= N + 10
    ticks = [m.tick for _, m in received]
    assert ticks[:N + 10] == list(range(N)) + list(range(10))
    first_pass = received[N - 1][0] - received[0][0]
    assert abs(first_pass - 1.49 / 3) < 0.2, first_pass


def test_play_errors(tmp_path, ros2_exe, cli_env):
    """A rate of 0 is a usage error; a directory that is no bag fails with rosbag2's prefix."""
    bag = _write_run(tmp_path / 'run')
    result = run_ros2(ros2_exe, cli_env, 'bag', 'play', str(bag), '--rate', '0')
    assert result.returncode == 2
    assert result.stderr.endswith(
        'ros2 bag play: error: argument -r/--rate: 0 is not in the valid range (> 0.0)\n')
    os.mkdir(tmp_path / 'empty')
    result = run_ros2(ros2_exe, cli_env, 'bag', 'play', str(tmp_path / 'empty'))
    assert result.returncode == 1
    assert result.stderr.startswith('[ERROR] [ros2bag]: ')
