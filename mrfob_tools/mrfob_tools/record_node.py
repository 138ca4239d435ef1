"""``ros2 run mrfob_tools record [-o BAG] [TOPIC ...]``: record mrfob runs into a rosbag2 bag.

Subscriptions are raw (``raw=True``): the serialized CDR bytes go to
:class:`mrfob_tools.bag.BagWriter` untouched, with the message definitions stored (MCAP by
default, ``--storage sqlite3`` on request). Timestamps are the reception time on the node's
clock [ns] (simulation time with ``--ros-args -p use_sim_time:=true``); analysis uses the
header stamps.

Topics: with ``--all``, every topic of the graph except hidden ones (a name part starting
with ``_``) whose type has a message definition (rosbag2's ``-a``). With no TOPIC given,
every topic of the mrfob contract present in the graph
(actuator_state, sim_ground_truth, environment_state, tau_m_cmd, controller_state, tau_ref,
joint_states, the arm's contact_wrench, resolved in the node's namespace; and /diagnostics,
the nodes' health once a second), every topic whose type belongs to a ``--types-package``
(default ``mrfob_interfaces``; catches namespaced nodes), ``/parameter_events``, and
``/clock`` when a node publishes it (lockstep mode). The graph is re-examined every
``--discovery-period`` seconds, so nodes started after the recorder are recorded too. With
TOPIC arguments, exactly those topics are recorded, each as soon as it appears.

QoS: best effort (keep last ``--depth``) for topics whose publishers are best effort, reliable
otherwise (``/parameter_events``), volatile. SIGINT and SIGTERM close the bag cleanly (MCAP
summary, ``metadata.yaml``); a SIGKILL loses the unfinished chunk only (see
:mod:`mrfob_tools.bag.writer`). At exit the counters are printed: received (callbacks),
written, dropped (received but not written). Exit status: 0, 1 on a bag error, 2 on bad
arguments.

Messages lost in transport are not counted: rclpy's ``message_lost`` event deadlocks with
rmw_fastrtps 8.4 (the Jazzy wheels), an AB-BA lock inversion between ``take_event`` and
Fast DDS's ``on_sample_lost`` (fixed upstream in ros2/rmw_fastrtps#890). Armed, it froze the
recorder in 5 of 8 runs of 20-40 s beside two CPU hogs (gdb showed the two threads waiting
on each other's mutex): the bag stopped as early as 20 s into a 45 s run, silently,
and never got its metadata.yaml.
Compare ``received`` with what was published instead (``benchmarks/bench_bag.py``), or the
controller's ``tick`` counter in the bag (``analyze`` reports the ticks missing from it).
"""

from __future__ import annotations

from dataclasses import dataclass
import datetime
import functools
import importlib
import shlex
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from mrfob_control.ros.runner import destroyed_on_failure
from mrfob_control.ros.timing import PUBLISHER_HISTORY
from mrfob_tools.bag import BagWriter, mrfob_typestore, STORAGES
from mrfob_tools.bag.errors import BagError, BagExistsError
from mrfob_tools.cli import CommandParser, report_error

__all__ = ['MRFOB_TOPICS', 'RecordNode', 'TopicCounters', 'main']

MRFOB_TOPICS = ('actuator_state', 'sim_ground_truth', 'environment_state', 'tau_m_cmd',
                'controller_state', 'tau_ref', 'joint_states', 'contact_wrench', '/diagnostics')
PARAMETER_EVENTS = '/parameter_events'
CLOCK = '/clock'


@dataclass
class TopicCounters:
    """Per-topic message counters [1]."""

    msgtype: str
    received: int = 0
    written: int = 0
    dropped: int = 0


def _offered(infos) -> tuple[bool, bool]:
    """(reliable, transient local): what every writer of ``infos`` offers (none: neither).

    Transient local where every writer keeps its history for late readers (the nodes'
    real-time publishers): a recorder matched after they started still gets their first
    messages.
    """
    infos = list(infos)
    return (bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                                for i in infos),
            bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                for i in infos))


def _message_class(type_name: str):
    """Return the Python class of 'pkg/msg/Name' (rosidl_runtime_py is not on pip)."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class RecordNode(Node):
    """Subscribe raw to the chosen topics and write every message to ``writer``.

    Parameters
    ----------
    writer : an open :class:`~mrfob_tools.bag.BagWriter`; closed by :meth:`close`.
    topics : explicit topic names; None: discover the default set (module docstring).
    type_packages : packages whose message types are recorded in discovery mode.
    depth : subscription queue depth [messages]. discovery_period : graph re-examination [s].
    all_topics : record every topic that is not hidden (``topics`` must be None).
    """

    @destroyed_on_failure
    def __init__(self, writer: BagWriter, *, topics: list[str] | None = None,
                 type_packages: tuple[str, ...] = ('mrfob_interfaces',),
                 depth: int = PUBLISHER_HISTORY,
                 discovery_period: float = 0.5, node_name: str = 'mrfob_recorder',
                 all_topics: bool = False, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self.writer = writer
        self.all_topics = all_topics and topics is None
        self.depth = depth
        self.type_packages = tuple(type_packages)
        self.explicit = None if topics is None else [self.resolve_topic_name(t) for t in topics]
        self.contract = {self.resolve_topic_name(t) for t in MRFOB_TOPICS}
        self.counters: dict[str, TopicCounters] = {}
        self._subs = {}
        self._qos: dict[str, tuple] = {}  # topic -> (class, bag connection, reliable, durable)
        self._skipped: set[str] = set()
        self._store = writer.typestore or mrfob_typestore()
        self._sim_time = self.get_parameter('use_sim_time').value
        # The clock's own handle: Clock.now() builds an rclpy Time per call, 4 % of a
        # lockstep run's time (py-spy of `make experiment`); the nanoseconds are the same.
        self._clock_handle = self.get_clock().handle
        self.t_start = time.monotonic()
        self._closed = False
        self.discover()
        # Discovery runs on the steady clock: with use_sim_time, simulation time stands still
        # until the run starts, and the run may wait for this recorder to subscribe.
        self._timer = self.create_timer(discovery_period, self._on_timer,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ---------------------------------------------------------------------------------------
    def _wanted(self, topic: str, type_name: str, publishers: int) -> bool:
        if self.explicit is not None:
            return topic in self.explicit
        if self.all_topics:
            return not any(part.startswith('_') for part in topic.split('/'))
        if topic in self.contract or topic == PARAMETER_EVENTS:
            return True
        if topic == CLOCK:
            return publishers > 0  # a /clock publisher means lockstep (simulation time)
        return type_name.split('/')[0] in self.type_packages

    def discover(self) -> None:
        """Subscribe to every wanted topic of the graph not subscribed yet."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                # Known only from its subscribers so far: wait for a publisher, whose QoS
                # decides ours (a reliable reader never matches a best-effort writer).
                continue
            if not self._wanted(topic, types[0], len(infos)):
                continue
            if len(types) != 1:
                self._skip(topic, f'{len(types)} types on one topic: {types}')
                continue
            self._subscribe(topic, types[0], infos)

    def _skip(self, topic: str, why: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f'not recording {topic}: {why}')

    def _subscribe(self, topic: str, type_name: str, infos) -> None:
        if type_name not in self._store.fielddefs:
            self._skip(topic, f'no message definition for {type_name}')
            return
        try:
            cls = _message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self._skip(topic, f'cannot import {type_name}: {exc}')
            return
        reliable, durable = _offered(infos)
        conn = self.writer.add_connection(topic, type_name)
        self.counters[topic] = TopicCounters(type_name)
        self._qos[topic] = (cls, conn, reliable, durable)
        self._create(topic)
        self.get_logger().info(
            f'recording {topic} [{type_name}] ({"reliable" if reliable else "best effort"})')

    def _create(self, topic: str) -> None:
        cls, conn, reliable, durable = self._qos[topic]
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=self.depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE)
        callback = functools.partial(self._on_message, conn, self.counters[topic])
        # No message_lost event callbacks: they deadlock this rmw (module docstring).
        self._subs[topic] = self.create_subscription(cls, topic, callback, qos, raw=True)

    def _requalify(self) -> None:
        """Ask less of a topic whose new writer offers less (it would not match otherwise).

        A reliable, transient-local subscription does not match a best-effort or volatile
        writer that came later (a lockstep node, a user's ``ros2 topic pub``): the topic is
        then subscribed again with what every writer offers.
        """
        for topic, (cls, conn, reliable, durable) in list(self._qos.items()):
            if not (reliable or durable):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:  # no writer now (a node restarting): nothing to match
                continue
            now = _offered(infos)
            weaker = (reliable and now[0], durable and now[1])
            if weaker != (reliable, durable):
                self.destroy_subscription(self._subs[topic])
                self._qos[topic] = (cls, conn, *weaker)
                self._create(topic)
                self.get_logger().info(f'recording {topic} again: a writer offers less '
                                       f'({"reliable" if weaker[0] else "best effort"}, '
                                       f'{"transient local" if weaker[1] else "volatile"})')

    def _on_message(self, conn, counters: TopicCounters, data: bytes) -> None:
        counters.received += 1
        if self._closed:
            counters.dropped += 1
            return
        if self._sim_time:
            with self._clock_handle:
                stamp = self._clock_handle.get_now().nanoseconds
        else:
            stamp = time.time_ns()
        try:
            self.writer.write(conn, stamp, data)
        except (BagError, OSError, ValueError) as exc:
            counters.dropped += 1
            if counters.dropped == 1:
                self.get_logger().error(f'cannot write {conn.topic}: {exc}')
            return
        counters.written += 1

    def _on_timer(self) -> None:
        if self._closed:
            return
        if self.explicit is None or len(self._subs) < len(self.explicit):
            self.discover()
        self._requalify()
        self.writer.flush()

    # ---------------------------------------------------------------------------------------
    def totals(self) -> TopicCounters:
        """Return the counters summed over topics."""
        total = TopicCounters('')
        for c in self.counters.values():
            total.received += c.received
            total.written += c.written
            total.dropped += c.dropped
        return total

    def close(self) -> None:
        """Close the bag (summary and metadata.yaml); later messages count as dropped."""
        if not self._closed:
            self._closed = True
            self.writer.close()

    def summary(self) -> str:
        """Return the counters as text: one line for the bag, one per topic."""
        t = self.totals()
        lines = [f'recorded {self.writer.path}: received {t.received}, written {t.written}, '
                 f'dropped {t.dropped} in {time.monotonic() - self.t_start:.1f} s']
        for topic, c in sorted(self.counters.items()):
            lines.append(f'  {topic} [{c.msgtype}]: received {c.received}, written {c.written},'
                         f' dropped {c.dropped}')
        return '\n'.join(lines)


def _parser() -> CommandParser:
    p = CommandParser(prog='record', description='Record mrfob topics into a rosbag2 bag.')
    p.add_argument('topics', nargs='*', metavar='TOPIC',
                   help='topics to record (default: discover the mrfob topics, '
                        '/parameter_events and /clock in lockstep)')
    p.add_argument('--all', action='store_true',
                   help='record every topic of the graph except hidden ones (no TOPIC)')
    p.add_argument('-o', '--output', default=None,
                   help='bag directory to create (default: mrfob_YYYYmmdd_HHMMSS)')
    p.add_argument('-s', '--storage', choices=STORAGES, default='mcap',
                   help='storage format (default: mcap)')
    p.add_argument('--overwrite', action='store_true',
                   help='replace an existing bag directory at --output')
    p.add_argument('--max-bag-duration', type=float, default=None, metavar='S',
                   help='start a new storage file every S seconds of message time [s]')
    p.add_argument('--max-bag-size', type=int, default=None, metavar='BYTES',
                   help='start a new storage file when the current one reaches BYTES [bytes]')
    p.add_argument('--types-package', action='append', default=None, metavar='PKG',
                   help='in discovery mode, record topics whose type is in PKG '
                        '(repeatable; default: mrfob_interfaces)')
    p.add_argument('--depth', type=int, default=PUBLISHER_HISTORY,
                   help='subscription queue depth [messages], at least the real-time '
                        "publishers' history so that their first messages fit")
    p.add_argument('--duration', type=float, default=None, metavar='S',
                   help='stop after S seconds of wall-clock time [s] (default: until Ctrl-C)')
    p.add_argument('--executor', choices=('events', 'single'), default='events',
                   help='rclpy executor: EventsExecutor driven by spin_once (default, '
                        'faster) or SingleThreadedExecutor')
    return p


def main(args=None) -> int:
    """Record until SIGINT/SIGTERM (or --duration); print the counters; return exit status."""
    from mrfob_control.ros.runner import stop_signals
    from mrfob_control.ros.transport import choose_transport, reclaim_dead_segments
    from rclpy.utilities import remove_ros_args

    # The nodes' transport and clean-up (mrfob_control.ros.entry): without it the recorder
    # alone kept Fast DDS's shared memory, and left its segment in /dev/shm when killed.
    choose_transport()
    reclaim_dead_segments()
    argv = sys.argv if args is None else args
    parser = _parser()
    opts = parser.parse_args(remove_ros_args(argv)[1:])
    if opts.all and opts.topics:
        parser.error('--all records every topic: give no TOPIC with it')
    output = opts.output or datetime.datetime.now().strftime('mrfob_%Y%m%d_%H%M%S')
    try:
        writer = BagWriter(output, storage=opts.storage, overwrite=opts.overwrite,
                           split_duration=opts.max_bag_duration,
                           split_size=opts.max_bag_size).open()
    except BagExistsError as exc:
        # The writer's message names its keyword argument; a user of this command needs the flag.
        return report_error('record', f'{exc.path} exists already; not overwriting (use record '
                            f'-o {shlex.quote(str(exc.path))} --overwrite)', 1)
    except BagError as exc:
        return report_error('record', exc, 1)
    with stop_signals(argv) as stop:
        _record(writer, opts, stop)
    return 0


def _record(writer: BagWriter, opts, stop: list[int]) -> None:
    import rclpy

    node = None
    try:
        node = RecordNode(writer, topics=opts.topics or None,
                          type_packages=tuple(opts.types_package or ('mrfob_interfaces',)),
                          depth=opts.depth, all_topics=opts.all)
        if opts.executor == 'events':
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor()
        else:
            executor = SingleThreadedExecutor()
        executor.add_node(node)
        print(f'recording to {writer.path} (Ctrl-C to stop)', flush=True)
        deadline = None if opts.duration is None else time.monotonic() + opts.duration
        # spin_once in a loop: EventsExecutor.spin() does not work in this rclpy build.
        while not stop and rclpy.ok() and (deadline is None or time.monotonic() < deadline):
            executor.spin_once(timeout_sec=0.05)
    finally:
        if node is not None:
            node.close()
            print(node.summary(), flush=True)
            node.destroy_node()
        else:
            writer.close()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
