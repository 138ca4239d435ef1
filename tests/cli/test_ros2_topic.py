"""``ros2 topic list|info|echo|hz|pub`` against a live reference node and in-process probes.

Expected texts are ros2cli 0.32 (Jazzy) layouts (ros2topic/verb/*.py) filled with the values the
nodes of the test publish.
"""

from __future__ import annotations

import re
import signal
import time

import pytest
import yaml

from mrfob_control.reference_node import HEARTBEAT

from .conftest import running_reference, start_ros2, stop
from .helpers import run_beside, run_ros2

OFFSET = 0.35  # [N m] constant reference: every tau_ref sample equals it
RATE = 1.0 / HEARTBEAT  # [Hz] a constant reference is re-sent at the heartbeat only
REF_TYPE = 'mrfob_interfaces/msg/TorqueReference'
HZ_BLOCK = re.compile(
    r'average rate: (\d+\.\d{3})\n\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s '
    r'window: (\d+)\n')


@pytest.fixture(scope='module')
def reference(ros2_exe, cli_env):
    """Run a reference node publishing tau_ref = 0.35 N m (constant profile: at the heartbeat)."""
    yield from running_reference(ros2_exe, cli_env, f'offset:={OFFSET}')


def _topic(ros2_exe, env, verb, *args, timeout=60.0):
    return run_ros2(ros2_exe, env, 'topic', verb, *args, timeout=timeout)


# --------------------------------------------------------------------------- list, info


def test_list_shows_the_reference_topic_with_its_type(ros2_exe, cli_env, reference):
    """-t lists '/tau_ref [mrfob_interfaces/msg/TorqueReference]'; -c counts the same lines."""
    result = _topic(ros2_exe, cli_env, 'list', '-t')
    assert (result.returncode, result.stderr) == (0, '')
    lines = result.stdout.splitlines()
    assert f'/tau_ref [{REF_TYPE}]' in lines
    assert '/parameter_events [rcl_interfaces/msg/ParameterEvent]' in lines
    assert lines == sorted(lines)
    result = _topic(ros2_exe, cli_env, 'list')
    names = result.stdout.splitlines()
    assert names == [line.split(' ')[0] for line in lines]
    result = _topic(ros2_exe, cli_env, 'list', '-c')
    assert result.stdout == f'{len(names)}\n'


def test_list_verbose_counts_publishers(ros2_exe, cli_env, reference):
    """-v prints ros2cli's 'Published topics:' block with the reference's one publisher."""
    result = _topic(ros2_exe, cli_env, 'list', '-v')
    assert result.returncode == 0
    published, subscribed = result.stdout.split('\n\n', 1)
    assert published.startswith('Published topics:\n')
    assert f' * /tau_ref [{REF_TYPE}] 1 publisher' in published.splitlines()
    assert subscribed.startswith('Subscribed topics:\n')
    assert '/tau_ref' not in subscribed


def test_info_counts_and_verbose_endpoint(ros2_exe, cli_env, reference):
    """info: type and one publisher, no subscription; -v names the node and its reliability."""
    result = _topic(ros2_exe, cli_env, 'info', '/tau_ref')
    assert (result.returncode, result.stdout) == (
        0, f'Type: {REF_TYPE}\nPublisher count: 1\nSubscription count: 0\n')
    result = _topic(ros2_exe, cli_env, 'info', '/tau_ref', '-v')
    assert result.returncode == 0
    assert result.stdout.startswith(f'Type: {REF_TYPE}\n\nPublisher count: 1\n\n'
                                    'Node name: reference\nNode namespace: /\n')
    assert 'Endpoint type: PUBLISHER\n' in result.stdout
    assert '  Reliability: RELIABLE\n' in result.stdout  # publisher_qos in real time
    assert result.stdout.endswith('Subscription count: 0\n\n')
    result = _topic(ros2_exe, cli_env, 'info', '/no_such_topic', '--spin-time', '0.5')
    assert (result.returncode, result.stdout, result.stderr) == (
        1, '', "Unknown topic '/no_such_topic'\n")


# --------------------------------------------------------------------------- echo


def test_echo_once_prints_one_message_with_the_offset(ros2_exe, cli_env, reference):
    """One YAML message (ros2cli layout) then '---'; tau_ref is the 0.35 N m offset."""
    t0 = time.time()
    result = _topic(ros2_exe, cli_env, 'echo', '--once', '/tau_ref')
    assert (result.returncode, result.stderr) == (0, '')
    lines = result.stdout.splitlines()
    assert lines[0:2] == ['header:', '  stamp:']
    assert re.fullmatch(r'    sec: \d+', lines[2])
    assert re.fullmatch(r'    nanosec: \d+', lines[3])
    assert lines[4:] == ["  frame_id: ''", f'tau_ref: {OFFSET}', '---']
    message = yaml.safe_load(result.stdout.split('---\n')[0])
    assert abs(message['header']['stamp']['sec'] - t0) < 60.0  # wall-clock stamp of now


def test_echo_arms_no_message_lost_event(cli_env, reference, monkeypatch, capfd):
    """In process: the echo's subscription has no message_lost handler (it deadlocks this rmw).

    --no-lost-messages is still accepted (ros2cli's option).
    """
    from rclpy.event_handler import QoSSubscriptionEventType
    from rclpy.node import Node
    from ros2_pip.cli import main

    lost = QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST
    for key, value in cli_env.items():
        monkeypatch.setenv(key, value)
    subscriptions = []
    create = Node.create_subscription

    def spy(self, *args, **kwargs):
        sub = create(self, *args, **kwargs)
        subscriptions.append(sub)
        return sub

    monkeypatch.setattr(Node, 'create_subscription', spy)
    for extra in ([], ['--no-lost-messages']):
        del subscriptions[:]
        assert main(['topic', 'echo', '--once', *extra, '/tau_ref']) in (None, 0)
        assert f'tau_ref: {OFFSET}' in capfd.readouterr().out
        assert subscriptions
        assert [h for sub in subscriptions for h in sub.event_handlers
                if h.event_type == lost] == []


def test_echo_field_and_no_arr(ros2_exe, cli_env, reference):
    """--field tau_ref prints the bare value; --field header.stamp a sub-message."""
    result = _topic(ros2_exe, cli_env, 'echo', '--once', '/tau_ref', '--field', 'tau_ref')
    assert (result.returncode, result.stdout) == (0, f'{OFFSET}\n---\n')
    result = _topic(ros2_exe, cli_env, 'echo', '--once', '/tau_ref', '--field',
                    'header.stamp', '--csv')
    assert result.returncode == 0
    sec, nanosec = result.stdout.splitlines()[0].split(',')
    assert sec.isdigit() and nanosec.isdigit() and int(nanosec) < 10**9


def test_echo_errors(ros2_exe, cli_env, reference):
    """An unknown topic, field or type: ros2cli's one-line errors, exit status 1."""
    result = _topic(ros2_exe, cli_env, 'echo', '--once', '/no_such_topic', '--spin-time', '0.5')
    assert (result.returncode, result.stdout, result.stderr) == (
        1, 'WARNING: topic [/no_such_topic] does not appear to be published yet\n',
        'Could not determine the type for the passed topic\n')
    result = _topic(ros2_exe, cli_env, 'echo', '--once', '/tau_ref', '--field', 'bogus')
    assert (result.returncode, result.stderr) == (
        1, "Invalid field 'bogus': 'TorqueReference' object has no attribute 'bogus'\n")
    result = _topic(ros2_exe, cli_env, 'echo', '--once', '/tau_ref', 'no_pkg/msg/Nothing')
    assert (result.returncode, result.stderr) == (1, 'The passed message type is invalid\n')
    result = _topic(ros2_exe, cli_env, 'echo', '--once', '/tau_ref', '--field', '..')
    assert (result.returncode, result.stderr) == (1, "Invalid field value '..'\n")


def test_echo_reliable_request_misses_a_best_effort_publisher(ros, ros2_exe, cli_env):
    """Forcing --qos-reliability reliable matches no best-effort writer: nothing in 2 s."""
    from mrfob_interfaces.msg import TorqueReference
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    node = ros.add(Node('best_effort_reference', context=ros.context))
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub = node.create_publisher(TorqueReference, '/best_effort_tau_ref', qos)
    node.create_timer(0.02, lambda: pub.publish(TorqueReference(tau_ref=0.5)))
    rc, out, _ = run_beside(ros, ros2_exe, cli_env, 'topic', 'echo', '--once',
                            '/best_effort_tau_ref', '--field', 'tau_ref', '--timeout', '20')
    assert (rc, out) == (0, '0.5\n---\n')  # the writer is there and publishing
    rc, out, _ = run_beside(ros, ros2_exe, cli_env, 'topic', 'echo', '--once',
                            '/best_effort_tau_ref', '--timeout', '2', '--qos-reliability',
                            'reliable')
    assert (rc, out) == (0, '')


def test_echo_adapts_to_a_reliable_transient_local_publisher(ros, ros2_exe, cli_env):
    """A message latched before echo starts arrives only because echo asks transient local."""
    from mrfob_interfaces.msg import TorqueReference
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    node = ros.add(Node('latched_reference', context=ros.context))
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(TorqueReference, '/latched_tau_ref', qos)
    pub.publish(TorqueReference(tau_ref=-1.25))
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'topic', 'echo', '--once',
                              '/latched_tau_ref', '--field', 'tau_ref', '--timeout', '20')
    assert (rc, out, err) == (0, '-1.25\n---\n', '')
    # --spin-time 10: found within the default 3.5 s in isolation, once not during make test
    # (then 'does not appear to be published yet', exit 1); the wait ends on discovery.
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'topic', 'echo', '--once',
                              '/latched_tau_ref', '--timeout', '3', '--qos-durability',
                              'volatile', '--spin-time', '10')
    assert (rc, out) == (0, '')  # volatile: the latched sample is not handed over


# --------------------------------------------------------------------------- hz


@pytest.mark.serial  # a 20 Hz rate within 5 %, over wall time
def test_hz_reports_the_reference_rate_within_5_percent(ros2_exe, cli_env, reference):
    """Three blocks of ros2cli's hz layout; the last average rate is 50 Hz +- 5 %."""
    process = start_ros2(ros2_exe, cli_env, 'topic', 'hz', '/tau_ref', '--window', '100')
    out = ''
    deadline = time.monotonic() + 60.0
    while len(HZ_BLOCK.findall(out)) < 3 and time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        out += line
    rc, rest, err = stop(process, signal.SIGINT)
    blocks = HZ_BLOCK.findall(out)
    assert len(blocks) == 3, out + rest + err
    rate, window = float(blocks[-1][0]), int(blocks[-1][1])
    assert abs(rate - RATE) <= 0.05 * RATE, out
    assert 2 <= int(blocks[0][1]) <= window <= 100
    assert rc == 2  # Ctrl-C: ros2cli's KeyboardInterrupt -> signal.SIGINT
    assert 'Traceback' not in err


# --------------------------------------------------------------------------- pub

# The publisher counts the probe as matched once it has discovered the probe's reader; the
# reader may discover the writer later (a loaded machine: past the default 0.1 s keep-alive),
# and a reliable writer can only repeat what the reader missed while it still exists.
KEEP_ALIVE = ('--keep-alive', '2.0')


def test_pub_once_reaches_a_probe(ros, ros2_exe, cli_env):
    """--once waits for the probe, publishes tau_ref 0.7 once; ros2cli's lines on stdout."""
    from mrfob_interfaces.msg import TorqueReference

    received = ros.probe('/cli_tau_ref', TorqueReference, 10)
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'topic', 'pub', '--once', *KEEP_ALIVE,
                              '/cli_tau_ref', REF_TYPE, '{tau_ref: 0.7}')
    assert (rc, err) == (0, '')
    waiting = 'Waiting for at least 1 matching subscription(s)...\n'  # once per second waited
    assert out.startswith(waiting * out.count(waiting))
    assert out[len(waiting) * out.count(waiting):] == (
        'publisher: beginning loop\n'
        'publishing #1: mrfob_interfaces.msg.TorqueReference(header=std_msgs.msg.Header('
        "stamp=builtin_interfaces.msg.Time(sec=0, nanosec=0), frame_id=''), tau_ref=0.7)\n\n")
    assert ros.spin_until(lambda: len(received) >= 1, timeout=5.0)
    ros.spin_for(0.2)
    assert [m.tau_ref for _, m in received] == [0.7]


def test_pub_times_with_header_auto_stamps_each_message(ros, ros2_exe, cli_env):
    """-t 3 at 20 Hz with header: auto: three messages stamped now, two periods (0.1 s) apart."""
    from mrfob_interfaces.msg import TorqueReference

    received = ros.probe('/cli_tau_ref_t', TorqueReference, 10)
    t0 = time.time()
    rc, out, err = run_beside(ros, ros2_exe, cli_env, 'topic', 'pub', '-t', '3', '-r', '20',
                              '-p', '3', *KEEP_ALIVE, '/cli_tau_ref_t', REF_TYPE,
                              '{header: auto, tau_ref: -0.5}')
    assert (rc, err) == (0, '')
    assert out.count('publishing #') == 1 and 'publishing #3: ' in out  # -p 3: every 3rd
    assert ros.spin_until(lambda: len(received) >= 3, timeout=5.0)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in received]
    assert [m.tau_ref for _, m in received] == [-0.5] * 3
    assert all(abs(s - t0) < 30.0 for s in stamps)
    # each stamped when published; a 20 Hz timer never fires early: >= 2 periods in all
    assert stamps == sorted(stamps) and 0.099 <= stamps[-1] - stamps[0] < 5.0, stamps


def test_pub_errors(ros2_exe, cli_env):
    """A non-mapping value, an unknown field and an unknown type: one line, exit status 1."""
    result = _topic(ros2_exe, cli_env, 'pub', '--once', '/x', REF_TYPE, '[1]')
    assert (result.returncode, result.stderr) == (
        1, 'The passed value needs to be a dictionary in YAML format\n')
    result = _topic(ros2_exe, cli_env, 'pub', '--once', '-w', '0', '/x', REF_TYPE,
                    '{bogus: 1}')
    assert (result.returncode, result.stderr) == (
        1, "Failed to populate field: 'TorqueReference' object has no attribute 'bogus'\n")
    result = _topic(ros2_exe, cli_env, 'pub', '--once', '/x', 'std_msgs/msg/Nothing')
    assert (result.returncode, result.stderr) == (1, 'The passed message type is invalid\n')
    result = _topic(ros2_exe, cli_env, 'pub', '/x', REF_TYPE, '{}', '--once', '-t', '2')
    assert result.returncode == 2
    assert 'argument -t/--times: not allowed with argument -1/--once' in result.stderr


# --------------------------------------------------------------------------- Ctrl-C


def _lines_within(process, n: int, timeout: float) -> int:
    """Read stdout lines of ``process`` until ``n`` came or ``timeout`` [s]; return how many."""
    import select

    count, deadline = 0, time.monotonic() + timeout
    while count < n and time.monotonic() < deadline:
        ready, _, _ = select.select([process.stdout], [], [], 0.2)
        if ready and process.stdout.readline():
            count += 1
    return count


@pytest.mark.serial  # a 2 kHz topic
def test_ctrl_c_of_echo_and_hz_on_a_2khz_topic_says_nothing(ros2_exe, cli_env):
    """SIGINT lands inside a callback at 2 kHz: status 2 (ros2cli's), nothing on stderr.

    Before the spin loops deferred SIGINT, the EventsExecutor caught the KeyboardInterrupt in
    the callback and logged "[FATAL] Exception in 'subscriptions' callback" with a trace
    (echo 3 of 4 tries, hz 1 of 8).
    """
    actuator = start_ros2(ros2_exe, cli_env, 'run', 'mrfob_sim', 'actuator', '--ros-args',
                          '-r', '__node:=ctrl_c_actuator', '-r', 'actuator_state:=ctrl_c_state',
                          '-p', 'rate_hz:=2000.0')
    try:
        for verb, lines in (('echo', 200), ('echo', 200), ('echo', 200), ('hz', 2), ('hz', 2)):
            process = start_ros2(ros2_exe, cli_env, 'topic', verb, '/ctrl_c_state')
            got = _lines_within(process, lines, timeout=30.0)
            rc, out, err = stop(process, signal.SIGINT)
            assert got == lines, (verb, got, out, err)
            assert (rc, err) == (2, ''), (verb, rc, err)
    finally:
        stop(actuator, signal.SIGINT)
