r"""``ros2 topic list|info|echo|hz|pub``: topics of the graph, their messages and their rate.

Copied from ros2cli 0.32 (Jazzy), ``ros2topic/command/topic.py`` (``--include-hidden-topics``
on the command), ``ros2topic/api/__init__.py`` (hidden topics, ``get_msg_class`` and its
``WARNING: topic [...] does not appear to be published yet``, the ``--qos-*`` options and
``qos_profile_from_short_keys``) and ``ros2topic/verb/{list,info,echo,hz,pub}.py``:

- ``list [-t] [-c] [-v] [--include-hidden-topics]``: one name per line (``name [type]`` with
  ``-t``), the count with ``-c``, ros2cli's ``Published topics:`` / ``Subscribed topics:``
  blocks with ``-v``.
- ``info TOPIC [-v]``: ``Type:``, ``Publisher count:``, ``Subscription count:``; ``-v`` adds
  each endpoint (rclpy's ``TopicEndpointInfo``: node name and namespace, type, type hash,
  endpoint type, GID, QoS profile) with blank lines between, as ros2cli prints them.
  ``Unknown topic '<name>'`` (exit status 1).
- ``echo TOPIC [TYPE]``: messages as YAML (``ros2_pip.message``) each followed by ``---``;
  ``--once``, ``--field a.b``, ``--timeout``, ``--filter EXPR``, ``--csv``, ``--no-arr``,
  ``--no-str``, ``--truncate-length`` / ``--full-length``, ``--flow-style``, ``--raw``,
  ``--include-message-info``, ``--no-lost-messages`` (accepted; lost messages are never
  reported: the message_lost event deadlocks rmw_fastrtps 8.4, ros2/rmw_fastrtps#890).
  QoS as ros2cli's ``choose_qos``: the
  ``sensor_data`` profile (best effort, keep last 5, volatile) made reliable only when every
  publisher is reliable and transient local only when every publisher is, so it matches the
  mrfob nodes' best-effort state topics in real time and their reliable ones in lockstep;
  any ``--qos-*`` option replaces that with the named profile and overrides. Errors:
  ``Could not determine the type for the passed topic``, ``The passed message type is
  invalid``, ``Invalid field value '<f>'`` (exit status 1).
- ``hz TOPIC [--window N] [--filter EXPR] [--wall-time]``: ros2cli's ``ROSTopicHz`` (arrival
  times on the node's clock, a sliding window of N intervals), printed once per second of
  messages as ``average rate: %.3f\n\tmin: %.3fs max: %.3fs std dev: %.5fs window: N``,
  subscribed with ``qos_profile_sensor_data`` as ros2cli does.
- ``pub TOPIC TYPE [VALUES] [-r RATE] [-1/--once] [-t TIMES] [-w N] ...``: VALUES in YAML
  (``header: auto`` and a Time field ``now`` are stamped at each publication), ``publisher:
  beginning loop`` and ``publishing #N: <repr>`` lines, ``-1`` / ``-t`` wait for one matching
  subscription first (``Waiting for at least N matching subscription(s)...``), then publish
  and keep the node alive ``--keep-alive`` s. ``The passed value needs to be a dictionary in
  YAML format``, ``Failed to populate field: <why>`` (exit status 1).

Deviations from ros2cli: no daemon, and the discovery spin (``ros2_pip.node``) stops early
where the command needs one thing: echo and hz as soon as the topic has a publisher (so echo
chooses its QoS from the publishers seen by then), pub does not spin first (it waits for
subscriptions when asked to, as ros2cli, spinning meanwhile); list and info spin the whole
``--spin-time``. These waits replace their node as ``ros2_pip.node.DirectNode`` describes. echo and
hz spin an EventsExecutor (``spin_once`` in a loop) to keep up with 2 kHz topics (echo ``-i``
the SingleThreadedExecutor, which hands over the message info). echo's
``--field`` path is checked against the message type before subscribing. Left out: ``bw``,
``delay``, ``find``, ``type``, ``echo --raw`` with ``--csv``, argcomplete completers.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time

import yaml

from ros2_pip.message import get_message, message_to_yaml, set_message_fields
from ros2_pip.node import DirectNode, add_arguments as add_node_arguments, \
    deferred_interrupt

__all__ = ['DESCRIPTION', 'add_arguments']

DESCRIPTION = 'Various topic related sub-commands'
DEFAULT_TRUNCATE_LENGTH = 128  # ros2topic.verb.echo
DEFAULT_WINDOW_SIZE = 10000  # ros2topic.verb.hz
DEFAULT_WAIT_TIME = 0.1  # [s] ros2topic.verb.pub: period of the subscription check


# --------------------------------------------------------------------------- api


def positive_int(string: str) -> int:
    """Argparse type of ros2topic.api: an integer > 0."""
    try:
        value = int(string)
    except ValueError:
        value = -1
    if value <= 0:
        raise argparse.ArgumentTypeError('value must be a positive integer')
    return value


def positive_float(inval: str) -> float:
    """Argparse type of ros2topic.api: a float > 0."""
    try:
        ret = float(inval)
    except ValueError:
        raise argparse.ArgumentTypeError('Expects a floating point number') from None
    if ret <= 0.0:
        raise argparse.ArgumentTypeError('Value must be positive')
    return ret


def unsigned_int(string: str) -> int:
    """Argparse type of ros2cli.helpers: an integer >= 0."""
    try:
        value = int(string)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError('value must be non-negative integer')
    return value


def nonnegative_int(inval: str) -> int:
    """Argparse type of ros2topic.verb.pub: an integer >= 0."""
    ret = int(inval)
    if ret < 0:
        # The error message here gets completely swallowed by argparse
        raise ValueError('Value must be positive or zero')
    return ret


def get_topic_names_and_types(*, node, include_hidden_topics: bool = False) -> list:
    """(name, [types]) of the graph's topics, hidden ones only on request."""
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

    topic_names_and_types = node.get_topic_names_and_types()
    if not include_hidden_topics:
        topic_names_and_types = [
            (n, t) for (n, t) in topic_names_and_types if not topic_or_service_is_hidden(n)]
    return topic_names_and_types


def _expanded_name(node, topic: str) -> str:
    import rclpy
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        expanded_name = expand_topic_name(topic, node.get_name(), node.get_namespace())
    except ValueError as e:
        raise RuntimeError(e) from None
    try:
        validate_full_topic_name(expanded_name)
    except rclpy.exceptions.InvalidTopicNameException as e:
        raise RuntimeError(e) from None
    return expanded_name


def _get_msg_class(node, topic: str, include_hidden_topics: bool):
    """Message class of ``topic`` from the graph, None if the topic is not known."""
    expanded_name = _expanded_name(node, topic)
    for n, t in get_topic_names_and_types(node=node,
                                          include_hidden_topics=include_hidden_topics):
        if n == expanded_name:
            if len(t) > 1:
                raise RuntimeError(
                    f"Cannot echo topic '{topic}', as it contains more than one type: "
                    f"[{', '.join(t)}]")
            message_type = t[0]
            break
    else:
        return None
    try:
        return get_message(message_type)
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError(f"The message type '{message_type}' is invalid") from None


def get_msg_class(direct: DirectNode, topic: str, blocking: bool = False,
                  include_hidden_topics: bool = False):
    """Message class of ``topic``; with ``blocking`` wait for it (ros2topic.api)."""
    msg_class = _get_msg_class(direct.node, topic, include_hidden_topics)
    if msg_class:
        return msg_class
    print(f'WARNING: topic [{topic}] does not appear to be published yet')
    if blocking:
        while direct.context.ok():
            msg_class = _get_msg_class(direct.node, topic, include_hidden_topics)
            if msg_class:
                return msg_class
            direct.spin_once(timeout_sec=0.1)
    return None


def _has_publisher(direct: DirectNode, topic: str) -> bool:
    try:
        return direct.node.count_publishers(_expanded_name(direct.node, topic)) > 0
    except RuntimeError:
        return True  # an invalid name: stop waiting, the verb reports it


def add_qos_arguments(parser: argparse.ArgumentParser, subscribe_or_publish: str,
                      default_profile_str: str) -> None:
    """Add the ``--qos-*`` options of ros2topic.api (names, choices and help as there)."""
    import rclpy.qos

    parser.add_argument(
        '--qos-profile',
        choices=rclpy.qos.QoSPresetProfiles.short_keys(),
        help=(
            f'Quality of service preset profile to {subscribe_or_publish} with'
            f' (default: {default_profile_str})'),
        default=default_profile_str)
    default_profile = rclpy.qos.QoSPresetProfiles.get_from_short_key(default_profile_str)
    parser.add_argument(
        '--qos-depth', metavar='N', type=int,
        help=(
            f'Queue size setting to {subscribe_or_publish} with '
            '(overrides depth value of --qos-profile option)'))
    parser.add_argument(
        '--qos-history',
        choices=rclpy.qos.QoSHistoryPolicy.short_keys(),
        help=(
            f'History of samples setting to {subscribe_or_publish} with '
            '(overrides history value of --qos-profile option, default: '
            f'{default_profile.history.short_key})'))
    parser.add_argument(
        '--qos-reliability',
        choices=rclpy.qos.QoSReliabilityPolicy.short_keys(),
        help=(
            f'Quality of service reliability setting to {subscribe_or_publish} with '
            '(overrides reliability value of --qos-profile option, default: '
            'Compatible profile with running endpoints )'))
    parser.add_argument(
        '--qos-durability',
        choices=rclpy.qos.QoSDurabilityPolicy.short_keys(),
        help=(
            f'Quality of service durability setting to {subscribe_or_publish} with '
            '(overrides durability value of --qos-profile option, default: '
            'Compatible profile with running endpoints )'))
    parser.add_argument(
        '--qos-liveliness',
        choices=rclpy.qos.QoSLivelinessPolicy.short_keys(),
        help=(
            f'Quality of service liveliness setting to {subscribe_or_publish} with '
            '(overrides liveliness value of --qos-profile option'))
    parser.add_argument(
        '--qos-liveliness-lease-duration-seconds',
        type=float,
        help=(
            f'Quality of service liveliness lease duration setting to {subscribe_or_publish} '
            'with (overrides liveliness lease duration value of --qos-profile option'))


def profile_configure_short_keys(profile, reliability=None, durability=None, depth=None,
                                 history=None, liveliness=None,
                                 liveliness_lease_duration_s=None) -> None:
    """Apply the ``--qos-*`` overrides to ``profile`` (ros2topic.api)."""
    import rclpy.qos
    from rclpy.duration import Duration

    if history:
        profile.history = rclpy.qos.QoSHistoryPolicy.get_from_short_key(history)
    if durability:
        profile.durability = rclpy.qos.QoSDurabilityPolicy.get_from_short_key(durability)
    if reliability:
        profile.reliability = rclpy.qos.QoSReliabilityPolicy.get_from_short_key(reliability)
    if liveliness:
        profile.liveliness = rclpy.qos.QoSLivelinessPolicy.get_from_short_key(liveliness)
    if liveliness_lease_duration_s and liveliness_lease_duration_s >= 0:
        profile.liveliness_lease_duration = Duration(seconds=liveliness_lease_duration_s)
    if depth and depth >= 0:
        profile.depth = depth
    elif (profile.durability == rclpy.qos.QoSDurabilityPolicy.TRANSIENT_LOCAL
            and profile.depth == 0):
        profile.depth = 1


def _qos_from_args(args: argparse.Namespace):
    import rclpy.qos

    profile = rclpy.qos.QoSPresetProfiles.get_from_short_key(args.qos_profile)
    profile_configure_short_keys(
        profile, args.qos_reliability, args.qos_durability, args.qos_depth, args.qos_history,
        args.qos_liveliness, args.qos_liveliness_lease_duration_seconds)
    return profile


def _qos_overridden(args: argparse.Namespace) -> bool:
    return any(getattr(args, name) is not None for name in (
        'qos_reliability', 'qos_durability', 'qos_depth', 'qos_history', 'qos_liveliness',
        'qos_liveliness_lease_duration_seconds'))


def _expr_eval(expr: str):
    def eval_fn(m):
        return eval(expr)  # noqa: S307 (ros2cli's --filter: the user's own expression)
    return eval_fn


# --------------------------------------------------------------------------- list, info


def _list_main(args: argparse.Namespace):
    topic_info = []
    with DirectNode(args) as direct:
        topic_names_and_types = get_topic_names_and_types(
            node=direct.node, include_hidden_topics=args.include_hidden_topics)
        for (topic_name, topic_types) in topic_names_and_types:
            if args.verbose:
                pub_count = direct.node.count_publishers(topic_name)
                sub_count = direct.node.count_subscribers(topic_name)
                topic_info.append((topic_name, topic_types, pub_count, sub_count))
            else:
                topic_info.append((topic_name, topic_types, 0, 0))

    if args.count_topics:
        print(len(topic_names_and_types))
    elif topic_names_and_types:
        if args.verbose:
            print(_show_topic_info(topic_info, is_publisher=True))
            print(_show_topic_info(topic_info, is_publisher=False))
        else:
            for (topic_name, topic_types, _, _) in topic_info:
                msg = topic_name
                if args.show_types:
                    msg += f" [{', '.join(topic_types)}]"
                print(msg)
    return None


def _show_topic_info(topic_info, is_publisher: bool) -> str:
    message = ('Published' if is_publisher else 'Subscribed') + ' topics:\n'
    for (topic_name, topic_types, pub_count, sub_count) in topic_info:
        count = pub_count if is_publisher else sub_count
        if count:
            topic_types_formatted = ', '.join(topic_types)
            count_str = str(count) + ' ' + ('publisher' if is_publisher else 'subscriber') \
                + ('s' if count > 1 else '')
            message += f' * {topic_name} [{topic_types_formatted}] {count_str}\n'
    return message


def _info_main(args: argparse.Namespace):
    with DirectNode(args) as direct:
        node = direct.node
        topic_name = args.topic_name
        for (t_name, t_types) in get_topic_names_and_types(node=node,
                                                           include_hidden_topics=True):
            if t_name == topic_name:
                topic_types = t_types
                break
        else:
            return f"Unknown topic '{topic_name}'"

        line_end = '\n\n' if args.verbose else '\n'
        type_str = topic_types[0] if len(topic_types) == 1 else topic_types
        print(f'Type: {type_str}', end=line_end)
        print(f'Publisher count: {node.count_publishers(topic_name)}', end=line_end)
        if args.verbose:
            for info in node.get_publishers_info_by_topic(topic_name):
                print(info, end=line_end)
        print(f'Subscription count: {node.count_subscribers(topic_name)}', end=line_end)
        if args.verbose:
            for info in node.get_subscriptions_info_by_topic(topic_name):
                print(info, end=line_end)
    return None


# --------------------------------------------------------------------------- echo


def _choose_qos(node, args: argparse.Namespace):
    """ros2topic.verb.echo's choose_qos: sensor_data, adapted to the publishers seen."""
    from rclpy.qos import QoSDurabilityPolicy, QoSPresetProfiles, QoSReliabilityPolicy

    if _qos_overridden(args):
        return _qos_from_args(args)
    qos_profile = QoSPresetProfiles.get_from_short_key(args.qos_profile)
    pubs_info = node.get_publishers_info_by_topic(_expanded_name(node, args.topic_name))
    publishers_count = len(pubs_info)
    if publishers_count == 0:
        return qos_profile
    reliable = sum(i.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE for i in pubs_info)
    transient = sum(
        i.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for i in pubs_info)
    # If all endpoints are reliable, ask for reliable
    if reliable == publishers_count:
        qos_profile.reliability = QoSReliabilityPolicy.RELIABLE
    else:
        if reliable > 0:
            print(
                'Some, but not all, publishers are offering '
                'QoSReliabilityPolicy.RELIABLE. Falling back to '
                'QoSReliabilityPolicy.BEST_EFFORT as it will connect '
                'to all publishers'
            )
        qos_profile.reliability = QoSReliabilityPolicy.BEST_EFFORT
    # If all endpoints are transient_local, ask for transient_local
    if transient == publishers_count:
        qos_profile.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
    else:
        if transient > 0:
            print(
                'Some, but not all, publishers are offering '
                'QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling back to '
                'QoSDurabilityPolicy.VOLATILE as it will connect '
                'to all publishers'
            )
        qos_profile.durability = QoSDurabilityPolicy.VOLATILE
    return qos_profile


def _message_to_csv(msg, *, truncate_length=None, no_arr=False, no_str=False) -> str:
    """rosidl_runtime_py.convert.message_to_csv (field types from their type strings)."""
    import array

    import numpy

    from ros2_pip.message import _abbreviate_array_info

    def to_string(val, type_string=None):
        r = ''
        if isinstance(val, (list, tuple, array.array, numpy.ndarray)):
            if no_arr is True and type_string is not None:
                r = _abbreviate_array_info(val, type_string)
            else:
                for i, v in enumerate(val):
                    if r:
                        r += ','
                    if truncate_length is not None and i >= truncate_length:
                        r += '...'
                        break
                    r += to_string(v)
        elif isinstance(val, (bool, bytes, float, int, str, numpy.number)):
            if no_str is True and isinstance(val, str):
                val = f'<string length: <{len(val)}>>'
            elif isinstance(val, (bytes, str)):
                if truncate_length is not None and len(val) > truncate_length:
                    val = val[:truncate_length]
                    val += b'...' if isinstance(val, bytes) else '...'
            r = str(val)
        else:
            r = _message_to_csv(val, truncate_length=truncate_length, no_arr=no_arr,
                                no_str=no_str)
        return r

    return ','.join(to_string(getattr(msg, name), type_string)
                    for name, type_string in msg.get_fields_and_field_types().items())


class _Echo:
    """Subscription callback of ``ros2 topic echo`` (ros2topic.verb.echo.EchoVerb)."""

    def __init__(self, args: argparse.Namespace, field: list[str] | None) -> None:
        self.args = args
        self.field = field
        self.truncate_length = args.truncate_length if not args.full_length else None
        self.filter_fn = _expr_eval(args.filter_expr) if args.filter_expr else None
        self.done = False
        self.error: str | None = None

    def __call__(self, msg, info=None) -> None:
        if self.done:
            return
        submsg = msg
        if self.field is not None:
            for field in self.field:
                try:
                    submsg = getattr(submsg, field)
                except AttributeError as ex:
                    self.error = f"Invalid field '{'.'.join(self.field)}': {ex}"
                    self.done = True
                    return
        # Evaluate the current msg against the supplied expression
        if self.filter_fn is not None and not self.filter_fn(submsg):
            return
        if self.args.once:
            self.done = True
        args = self.args
        if not hasattr(submsg, 'get_fields_and_field_types'):
            # raw bytes, or a field that is not a message
            if args.include_message_info:
                print('---Got new message, message info:---')
                print(info)
                print('---Message data:---')
            print(submsg, end='\n---\n')
            return
        if args.csv:
            to_print = _message_to_csv(submsg, truncate_length=self.truncate_length,
                                       no_arr=args.no_arr, no_str=args.no_str)
            if args.include_message_info:
                to_print = f'{",".join(str(x) for x in info.values())},{to_print}'
            print(to_print)
            return
        if args.include_message_info:
            print(yaml.dump(info), end='---\n')
        print(message_to_yaml(submsg, truncate_length=self.truncate_length, no_arr=args.no_arr,
                              no_str=args.no_str, flow_style=args.flow_style), end='---\n')


def _check_field(message_type, field: list[str], text: str) -> None:
    """Fail early when ``field`` is not a path of fields of ``message_type``."""
    cls = message_type
    for i, name in enumerate(field):
        types = cls.get_fields_and_field_types() if hasattr(
            cls, 'get_fields_and_field_types') else {}
        if name not in types:
            raise RuntimeError(f"Invalid field '{text}': '{cls.__name__}' object has no "
                               f"attribute '{name}'")
        if i + 1 < len(field):
            try:
                cls = get_message(types[name])
            except (AttributeError, ModuleNotFoundError, ValueError):
                cls = None


def _echo_main(args: argparse.Namespace):
    field = None
    if args.field is not None:
        field = list(filter(None, args.field.split('.')))
        if not field:
            raise RuntimeError(f"Invalid field value '{args.field}'")

    # The EventsExecutor cannot hand a message info to a callback (SystemError in these
    # wheels), so -i spins the SingleThreadedExecutor.
    with DirectNode(args, events=not args.include_message_info, spin=False) as direct:
        direct.spin_until(lambda: _has_publisher(direct, args.topic_name), direct.wait_time,
                          restart=True)
        qos_profile = _choose_qos(direct.node, args)
        if args.message_type is None:
            message_type = get_msg_class(direct, args.topic_name, include_hidden_topics=True)
        else:
            try:
                message_type = get_message(args.message_type)
            except (AttributeError, ModuleNotFoundError, ValueError):
                raise RuntimeError('The passed message type is invalid') from None
        if message_type is None:
            raise RuntimeError('Could not determine the type for the passed topic')
        if field is not None and not args.raw:
            _check_field(message_type, field, args.field)

        echo = _Echo(args, field)
        # rclpy passes the message info to a callback that requires two arguments
        callback = (lambda msg, info: echo(msg, info)) if args.include_message_info \
            else echo
        # No message_lost event (ros2cli arms one unless --no-lost-messages): taking it
        # deadlocks against a Fast DDS receive thread in the rmw_fastrtps 8.4 of these wheels
        # (ros2/rmw_fastrtps#890), which froze the recorder under load (docs/realtime.md);
        # an echo would hang the same way, past Ctrl-C.
        direct.node.create_subscription(
            message_type, args.topic_name, callback, qos_profile, raw=args.raw)
        deadline = None if args.timeout is None else time.monotonic() + args.timeout
        with deferred_interrupt() as interrupted:
            while direct.context.ok() and not echo.done and not interrupted:
                if deadline is not None and time.monotonic() >= deadline:
                    break
                direct.spin_once(timeout_sec=0.1)
        if echo.error:
            raise RuntimeError(echo.error)
    return None


# --------------------------------------------------------------------------- hz


class ROSTopicHz:
    """Receives messages of one topic and computes their rate (ros2topic.verb.hz).

    ``times`` holds the last ``window_size`` intervals between arrivals [ns] on the node's
    clock (ROS time, i.e. simulation time with ``-s``; system time with ``--wall-time``).
    """

    def __init__(self, node, window_size: int, filter_expr=None, use_wtime: bool = False):
        from rclpy.clock import Clock, ClockType

        self.lock = threading.Lock()
        self.last_printed_tn = 0
        self.msg_t0 = -1
        self.msg_tn = 0
        self.times: list[int] = []
        self.filter_expr = filter_expr
        self.use_wtime = use_wtime
        self.window_size = window_size
        self._clock = node.get_clock()
        self._wall_clock = Clock(clock_type=ClockType.SYSTEM_TIME)

    def callback_hz(self, m) -> None:
        """Record the interval since the previous message."""
        # ignore messages that don't match filter
        if self.filter_expr is not None and not self.filter_expr(m):
            return
        with self.lock:
            # Uses ROS time as the default time source and Walltime only if requested
            curr_rostime = self._clock.now() if not self.use_wtime else self._wall_clock.now()
            # time reset
            if curr_rostime.nanoseconds == 0:
                if len(self.times) > 0:
                    print('time has reset, resetting counters')
                    self.times = []
                return
            curr = curr_rostime.nanoseconds
            if self.msg_t0 < 0 or self.msg_t0 > curr:
                self.msg_t0 = curr
                self.msg_tn = curr
                self.times = []
            else:
                self.times.append(curr - self.msg_tn)
                self.msg_tn = curr
            if len(self.times) > self.window_size:
                self.times.pop(0)

    def get_hz(self):
        """(rate [1/ns], min, max, std dev [ns], window) once per second of messages, or None."""
        if not self.times:
            return None
        if self.last_printed_tn == 0:
            self.last_printed_tn = self.msg_tn
            return None
        if self.msg_tn < self.last_printed_tn + 1e9:
            return None
        with self.lock:
            times = self.times
            n = len(times)
            mean = sum(times) / n
            rate = 1. / mean if mean > 0. else 0
            std_dev = math.sqrt(sum((x - mean)**2 for x in times) / n)
            max_delta = max(times)
            min_delta = min(times)
            self.last_printed_tn = self.msg_tn
        return rate, min_delta, max_delta, std_dev, n

    def print_hz(self) -> None:
        """Print the average publishing rate to screen."""
        ret = self.get_hz()
        if ret is None:
            return
        rate, min_delta, max_delta, std_dev, window = ret
        print(f'average rate: {rate * 1e9:.3f}\n\tmin: {min_delta * 1e-9:.3f}s '
              f'max: {max_delta * 1e-9:.3f}s std dev: {std_dev * 1e-9:.5f}s window: {window}')


def _hz_main(args: argparse.Namespace):
    from rclpy.qos import qos_profile_sensor_data

    filter_expr = _expr_eval(args.filter_expr) if args.filter_expr else None
    with DirectNode(args, events=True, spin=False) as direct:
        direct.spin_until(lambda: _has_publisher(direct, args.topic_name), direct.wait_time,
                          restart=True)
        # pause hz until topic is published
        msg_class = get_msg_class(direct, args.topic_name, blocking=True,
                                  include_hidden_topics=True)
        if msg_class is None:
            return None
        rt = ROSTopicHz(direct.node, args.window_size, filter_expr=filter_expr,
                        use_wtime=args.use_wtime)
        direct.node.create_subscription(msg_class, args.topic_name, rt.callback_hz,
                                        qos_profile_sensor_data)
        with deferred_interrupt() as interrupted:
            while direct.context.ok() and not interrupted:
                direct.spin_once(timeout_sec=0.1)
                rt.print_hz()
    return None


# --------------------------------------------------------------------------- pub


def _pub_main(args: argparse.Namespace):
    qos_profile = _qos_from_args(args)
    times = 1 if args.once else args.times
    values = sys.stdin.read() if args.stdin else args.values
    wait_matching = args.wait_matching_subscriptions \
        if args.wait_matching_subscriptions is not None else int(times != 0)
    with DirectNode(args, node_name=args.node_name, spin=False) as direct:
        return _publisher(direct, args.message_type, args.topic_name, values, 1. / args.rate,
                          args.print, times, wait_matching, args.max_wait_time_secs,
                          qos_profile, args.keep_alive)


def _publisher(direct: DirectNode, message_type: str, topic_name: str, values: str,
               period: float, print_nth: int, times: int, wait_matching_subscriptions: int,
               max_wait_time: float | None, qos_profile, keep_alive: float) -> str | None:
    """ros2topic.verb.pub.publisher: one publisher and its publish loop (maybe only once)."""
    try:
        msg_module = get_message(message_type)
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError('The passed message type is invalid') from None
    values_dictionary = yaml.safe_load(values)
    if not isinstance(values_dictionary, dict):
        return 'The passed value needs to be a dictionary in YAML format'

    def publisher():  # on the current node: waiting for subscriptions may replace it
        if 'publisher' not in direct.cache:
            direct.cache['publisher'] = direct.node.create_publisher(
                msg_module, topic_name, qos_profile)
        return direct.cache['publisher']

    def matched() -> bool:
        return publisher().get_subscription_count() >= wait_matching_subscriptions

    publisher()

    if wait_matching_subscriptions == 0 and max_wait_time is not None:
        return '--max-wait-time-secs option is only effective' \
            ' with --wait-matching-subscriptions, --once or --times'

    times_since_last_log = 0
    total_wait_time = 0.0
    while not matched():
        # Print a message reporting we're waiting each 1s, check condition each 100ms.
        if not times_since_last_log:
            print(
                f'Waiting for at least {wait_matching_subscriptions} matching subscription(s)...')
        if max_wait_time is not None and max_wait_time <= total_wait_time:
            return f'Timed out waiting for subscribers: Expected {wait_matching_subscriptions}' \
                f' subcribers but only got {publisher().get_subscription_count()} subscribers'
        times_since_last_log = (times_since_last_log + 1) % 10
        direct.spin_until(matched, DEFAULT_WAIT_TIME, restart=True)
        total_wait_time += DEFAULT_WAIT_TIME

    node = direct.node
    pub = publisher()
    msg = msg_module()
    try:
        timestamp_fields = set_message_fields(
            msg, values_dictionary, expand_header_auto=True, expand_time_now=True)
    except Exception as e:  # noqa: BLE001 (ros2cli reports any failure this way)
        return f'Failed to populate field: {e}'
    print('publisher: beginning loop')
    count = 0

    def timer_callback():
        stamp_now = node.get_clock().now().to_msg()
        for field_setter in timestamp_fields:
            field_setter(stamp_now)
        nonlocal count
        count += 1
        if print_nth and count % print_nth == 0:
            print(f'publishing #{count}: {msg!r}\n')
        pub.publish(msg)

    timer_callback()
    if times != 1:
        timer = node.create_timer(period, timer_callback)
        with deferred_interrupt() as interrupted:
            while (times == 0 or count < times) and direct.context.ok() and not interrupted:
                direct.spin_once(timeout_sec=0.1)
        # give some time for the messages to reach the wire before exiting
        time.sleep(keep_alive)
        node.destroy_timer(timer)
    else:
        # give some time for the messages to reach the wire before exiting
        time.sleep(keep_alive)
    return None


# --------------------------------------------------------------------------- parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--include-hidden-topics`` and the list/info/echo/hz/pub verbs to ``parser``."""
    parser.add_argument(
        '--include-hidden-topics', action='store_true',
        help='Consider hidden topics as well')
    verbs = parser.add_subparsers(
        title='Commands', metavar='Call `ros2 topic <command> -h` for more detailed usage.')

    p = verbs.add_parser('list', help='Output a list of available topics',
                         description='Output a list of available topics')
    add_node_arguments(p)
    p.add_argument('-t', '--show-types', action='store_true',
                   help='Additionally show the topic type')
    p.add_argument('-c', '--count-topics', action='store_true',
                   help='Only display the number of topics discovered')
    # duplicate the following argument from the command for visibility
    p.add_argument('--include-hidden-topics', action='store_true',
                   help='Consider hidden topics as well')
    p.add_argument('-v', '--verbose', action='store_true',
                   help='List full details about each topic')
    p.set_defaults(_main=_list_main)

    p = verbs.add_parser('info', help='Print information about a topic',
                         description='Print information about a topic')
    add_node_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument(
        '--verbose', '-v', action='store_true',
        help='Prints detailed information like the node name, node namespace, topic type, '
             'topic type hash, GUID, and QoS Profile of the publishers and subscribers to '
             'this topic')
    p.set_defaults(_main=_info_main)

    p = verbs.add_parser('echo', help='Output messages from a topic',
                         description='Output messages from a topic')
    _add_echo_arguments(p)
    p.set_defaults(_main=_echo_main)

    p = verbs.add_parser('hz', help='Print the average publishing rate to screen',
                         description='Print the average publishing rate to screen')
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument(
        '--window', '-w', dest='window_size', type=positive_int, default=DEFAULT_WINDOW_SIZE,
        help='window size, in # of messages, for calculating rate '
             f'(default: {DEFAULT_WINDOW_SIZE})', metavar='WINDOW')
    p.add_argument(
        '--filter', dest='filter_expr', default=None,
        help='only measure messages matching the specified Python expression', metavar='EXPR')
    p.add_argument(
        '--wall-time', dest='use_wtime', default=False, action='store_true',
        help='calculates rate using wall time which can be helpful'
             ' when clock is not published during simulation')
    add_node_arguments(p, strategy=False)
    p.set_defaults(_main=_hz_main)

    p = verbs.add_parser('pub', help='Publish a message to a topic',
                         description='Publish a message to a topic')
    _add_pub_arguments(p)
    p.set_defaults(_main=_pub_main)


def _add_echo_arguments(p: argparse.ArgumentParser) -> None:
    add_node_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument('message_type', nargs='?',
                   help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    add_qos_arguments(p, 'subscribe', 'sensor_data')
    p.add_argument('--csv', action='store_true',
                   help='Output all recursive fields separated by commas (e.g. for plotting). '
                        'If --include-message-info is also passed, the following fields are '
                        'prepended: source_timestamp, received_timestamp, '
                        'publication_sequence_number, reception_sequence_number.')
    p.add_argument('--field', type=str, default=None,
                   help="Echo a selected field of a message. Use '.' to select sub-fields. "
                        'For example, to echo the position field of a nav_msgs/msg/Odometry '
                        "message: 'ros2 topic echo /odom --field pose.pose.position'")
    p.add_argument('--full-length', '-f', action='store_true',
                   help='Output all elements for arrays, bytes, and string with a '
                        "length > '--truncate-length', by default they are truncated "
                        "after '--truncate-length' elements with '...''")
    p.add_argument('--truncate-length', '-l', type=unsigned_int,
                   default=DEFAULT_TRUNCATE_LENGTH,
                   help='The length to truncate arrays, bytes, and string to '
                        f'(default: {DEFAULT_TRUNCATE_LENGTH})')
    p.add_argument('--no-arr', action='store_true', help="Don't print array fields of messages")
    p.add_argument('--no-str', action='store_true',
                   help="Don't print string fields of messages")
    p.add_argument('--flow-style', action='store_true',
                   help='Print collections in the block style (not available with csv format)')
    p.add_argument('--no-lost-messages', action='store_true',
                   help='accepted for ros2cli compatibility: lost messages are never reported '
                   '(the event deadlocks rmw_fastrtps 8.4)')
    p.add_argument('--raw', action='store_true', help='Echo the raw binary representation')
    p.add_argument('--filter', dest='filter_expr',
                   help='Python expression to filter messages that are printed. Expression '
                        'can use Python builtins as well as m (the message).')
    p.add_argument('--once', action='store_true',
                   help='Print the first message received and then exit.')
    p.add_argument('--timeout', metavar='N', type=positive_float,
                   help='Set a timeout in seconds for waiting', default=None)
    p.add_argument('--include-message-info', '-i', action='store_true',
                   help='Shows the associated message info.')


def _add_pub_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/String')")
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        'values', nargs='?', default='{}',
        help='Values to fill the message with in YAML format '
             "(e.g. 'data: Hello World'), "
             'otherwise the message will be published with default values')
    group.add_argument('--stdin', action='store_true', help='Read values from standard input')
    p.add_argument('-r', '--rate', metavar='N', type=positive_float, default=1.0,
                   help='Publishing rate in Hz (default: 1)')
    p.add_argument('-p', '--print', metavar='N', type=int, default=1,
                   help='Only print every N-th published message (default: 1)')
    group = p.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true', help='Publish one message and exit')
    group.add_argument('-t', '--times', type=nonnegative_int, default=0,
                       help='Publish this number of times and then exit')
    p.add_argument(
        '-w', '--wait-matching-subscriptions', type=nonnegative_int, default=None,
        help='Wait until finding the specified number of matching subscriptions. '
             'Defaults to 1 when using "-1"/"--once"/"--times", otherwise defaults to 0.')
    p.add_argument(
        '--max-wait-time-secs', type=positive_float, default=None,
        help='This sets the maximum wait time in seconds if '
             '--wait-until-matching-subscriptions is set. '
             'By default, this flag is not set meaning the subscriber will wait endlessly.')
    p.add_argument('--keep-alive', metavar='N', type=positive_float, default=0.1,
                   help='Keep publishing node alive for N seconds after the last msg '
                        '(default: 0.1)')
    p.add_argument('-n', '--node-name', help='Name of the created publishing node')
    add_qos_arguments(p, 'publish', 'default')
    add_node_arguments(p, strategy=False)

