"""The recorder node: raw messages into a bag, in-process and as `ros2 run`, SIGINT and SIGKILL."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mrfob_tools.bag import BagWriter, decode_messages, open_bag, read_raw
from mrfob_tools.processes import start_group
import pytest

rclpy = pytest.importorskip('rclpy', reason='recorder tests need rclpy (run: make test)')
from mrfob_interfaces.msg import ControllerState, TorqueReference  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402

pytestmark = pytest.mark.ros
CS = 'mrfob_interfaces/msg/ControllerState'


class _Publisher(Node):
    """Publishes ControllerState (tick k, tau_ref = 0.01 k) and TorqueReference on demand."""

    def __init__(self, **kwargs):
        super().__init__('fake_controller', **kwargs)
        self.cs = self.create_publisher(ControllerState, 'controller_state',
                                        qos_profile_sensor_data)
        self.ref = self.create_publisher(TorqueReference, 'tau_ref', qos_profile_sensor_data)
        self.k = 0

    def publish_one(self):
        m = ControllerState()
        m.header.stamp.sec, m.header.stamp.nanosec = self.k // 1000, (self.k % 1000) * 10**6
        m.tick, m.tau_ref, m.mode, m.j_r = self.k, 0.01 * self.k, 'mrfob', 0.154
        self.cs.publish(m)
        r = TorqueReference()
        r.header = m.header
        r.tau_ref = m.tau_ref
        self.ref.publish(r)
        self.k += 1


def test_in_process_recorder_writes_every_message_with_its_values(ros, tmp_path):
    """300 published ControllerState/TorqueReference pairs are all written, values intact."""
    from mrfob_tools.record_node import RecordNode

    pub = ros.add(_Publisher(context=ros.context))
    writer = BagWriter(tmp_path / 'bag').open()
    rec = ros.add(RecordNode(writer, context=ros.context, discovery_period=0.1))
    assert ros.spin_until(lambda: {'/controller_state', '/tau_ref'} <= set(rec.counters))
    assert ros.spin_until(lambda: pub.cs.get_subscription_count() > 0)
    for _ in range(300):
        pub.publish_one()
        ros.executor.spin_once(timeout_sec=0.0)
    assert ros.spin_until(lambda: rec.totals().written >= 600, timeout=10.0)
    rec.close()
    assert rec.counters['/controller_state'].received == 300
    assert rec.totals().dropped == 0
    # No message_lost handler: with rmw_fastrtps 8.4 it deadlocks the recorder under load
    # (mrfob_tools.record_node's docstring).
    from rclpy.event_handler import QoSSubscriptionEventType
    lost = QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST
    assert [h for s in rec._subs.values() for h in s.event_handlers if h.event_type == lost] == []
    bag = open_bag(tmp_path / 'bag')
    assert not bag.recovered and '/parameter_events' in bag.topics
    raw = read_raw(bag)
    arr = decode_messages(raw['/controller_state'].data, CS, bag.typestore)
    assert arr['tick'].tolist() == list(range(300))
    assert arr['tau_ref'].tolist() == [0.01 * k for k in range(300)]
    assert set(arr['mode']) == {'mrfob'}


def test_explicit_topic_list_records_only_those_topics(ros, tmp_path):
    """With topics=['tau_ref'] the controller_state publisher is ignored."""
    from mrfob_tools.record_node import RecordNode

    pub = ros.add(_Publisher(context=ros.context))
    writer = BagWriter(tmp_path / 'bag').open()
    rec = ros.add(RecordNode(writer, topics=['tau_ref'], context=ros.context,
                             discovery_period=0.1))
    assert ros.spin_until(lambda: pub.ref.get_subscription_count() > 0)
    for _ in range(50):
        pub.publish_one()
        ros.executor.spin_once(timeout_sec=0.0)
    assert ros.spin_until(lambda: rec.totals().written >= 50)
    ros.executor.spin_once(timeout_sec=0.2)
    rec.close()
    assert set(open_bag(tmp_path / 'bag').topics) == {'/tau_ref'}


# ------------------------------------------------------------------------------------------
# subprocess: ros2 run mrfob_tools record
# ------------------------------------------------------------------------------------------
def _ros2() -> str:
    exe = shutil.which('ros2')
    if exe is None:
        pytest.fail('no `ros2` on PATH (run through scripts/in_env)', pytrace=False)
    return exe


def _start_recorder(bag, *extra):
    proc = start_group(
        [_ros2(), 'run', 'mrfob_tools', 'record', '-o', str(bag), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, 'PYTHONUNBUFFERED': '1'})
    return proc


def _publish_to(proc, ros, seconds: float, rate: float = 500.0) -> _Publisher:
    pub = ros.add(_Publisher(context=ros.context))
    ok = ros.spin_until(lambda: pub.cs.get_subscription_count() > 0
                        and pub.ref.get_subscription_count() > 0, timeout=20.0)
    if not ok:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f'recorder did not subscribe:\n{out}\n{err}')
    time.sleep(0.3)  # both subscriptions matched on the recorder side as well
    end = time.monotonic() + seconds
    next_t = time.monotonic()
    while time.monotonic() < end:
        pub.publish_one()
        next_t += 1.0 / rate
        time.sleep(max(0.0, next_t - time.monotonic()))
    return pub


@pytest.mark.serial  # best-effort messages at a real-time rate: 90 % of them must arrive
def test_ros2_run_record_closes_the_bag_on_sigint_and_prints_counters(ros, tmp_path):
    """After SIGINT: exit 0, a closed MCAP with summary, and counters equal to the bag's counts."""
    bag = tmp_path / 'run'
    proc = _start_recorder(bag)
    pub = _publish_to(proc, ros, 1.0)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    m = re.search(r'received (\d+), written (\d+), dropped (\d+)', out)
    assert m, out
    received, written, dropped = (int(x) for x in m.groups()[:3])
    assert dropped == 0 and written == received
    assert received >= 0.9 * 2 * pub.k  # two topics; same machine, best effort
    b = open_bag(bag)
    assert not b.recovered and b.message_count == written
    with next(bag.glob('*.mcap')).open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary().statistics.message_count == written
        ticks = [msg.tick for _, ch, _, msg in reader.iter_decoded_messages(
            topics=['/controller_state'])]
    assert ticks == sorted(ticks) and len(ticks) >= 0.9 * pub.k


@pytest.mark.serial  # 500 Hz for 2 s and a bound in seconds on what the kill loses
def test_sigkilled_recorder_leaves_a_bag_recovered_up_to_the_last_chunk(ros, tmp_path):
    """After SIGKILL, recovery returns an in-order prefix missing at most the last chunk.

    The last chunk holds at most 0.5 s of messages plus one 0.5 s flush period.
    """
    bag = tmp_path / 'killed'
    proc = _start_recorder(bag)
    rate = 500.0
    pub = _publish_to(proc, ros, 2.0, rate)
    time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert not (bag / 'metadata.yaml').exists()
    b = open_bag(bag)
    assert b.recovered
    ticks = decode_messages(read_raw(b, ['/controller_state'])['/controller_state'].data, CS,
                            b.typestore)['tick']
    assert ticks.size > 0 and (ticks[1:] > ticks[:-1]).all()
    assert ticks[-1] >= pub.k - 1 - 1.2 * rate  # lost: the last chunk only


def test_record_refuses_to_overwrite_an_existing_bag(tmp_path):
    """`record -o EXISTING` exits 1 with one line; with --overwrite it replaces the bag."""
    bag = tmp_path / 'old'
    with BagWriter(bag):
        pass
    proc = subprocess.run([_ros2(), 'run', 'mrfob_tools', 'record', '-o', str(bag)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.strip().count('\n') == 0 and 'exists already' in proc.stderr
    # It names the command's own flag, not the writer's keyword argument.
    assert f'(use record -o {bag} --overwrite)' in proc.stderr
    assert 'overwrite=True' not in proc.stderr
    proc = subprocess.run([_ros2(), 'run', 'mrfob_tools', 'record', '-o', str(bag),
                           '--overwrite', '--duration', '0.5'],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'recorded' in proc.stdout and (bag / 'metadata.yaml').is_file()
