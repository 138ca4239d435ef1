"""``ros2 topic echo TOPIC [TYPE]``: a topic's messages as YAML (or CSV), each then ``---``.

The QoS is chosen from the publishers seen by the time the topic has one (``ros2_pip.qos``).
No message_lost event is armed, and ``--no-lost-messages`` is accepted for that reason:
taking that event deadlocks against a Fast DDS receive thread in the rmw_fastrtps 8.4 of
these wheels (ros2/rmw_fastrtps#890), which froze the recorder under load and would hang an
echo past Ctrl-C.
"""

from __future__ import annotations

import argparse
import time

from ros2_pip.options import OWN_NODE, arg, nonnegative_int, positive_float
from ros2_pip.own_node import (deferred_interrupt, expanded_name, given_class, open_view,
                               topic_class, wait_for_publisher)

__all__ = ['args', 'main']

TRUNCATE = 128  # default --truncate-length


def args() -> tuple:
    """Return the arguments of ``topic echo`` (its QoS choices come from rclpy)."""
    from ros2_pip.qos import qos_args

    return (
        *OWN_NODE,
        arg('topic_name', help='the topic, e.g. /tau_ref'),
        arg('message_type', nargs='?',
            help="the message type, e.g. std_msgs/msg/String (default: the topic's)"),
        *qos_args('subscribe', 'sensor_data'),
        arg('--csv', action='store_true',
            help='one comma-separated line per message (with -i: the message info first)'),
        arg('--field', default=None, metavar='A.B',
            help='print only this field (sub-fields after dots), e.g. header.stamp'),
        arg('-f', '--full-length', action='store_true',
            help='never cut arrays, bytes and strings'),
        arg('-l', '--truncate-length', type=nonnegative_int, default=TRUNCATE, metavar='N',
            help='cut arrays, bytes and strings after N elements (default: %(default)s)'),
        arg('--no-arr', action='store_true', help='print the size of arrays, not their elements'),
        arg('--no-str', action='store_true', help='print the length of strings, not the text'),
        arg('--flow-style', action='store_true', help='print sequences in YAML flow style'),
        arg('--no-lost-messages', action='store_true',
            help='accepted: lost messages are never reported here (see the docs)'),
        arg('--raw', action='store_true', help='print the serialized bytes'),
        arg('--filter', dest='filter_expr', metavar='EXPR',
            help='print only messages for which this Python expression of m is true'),
        arg('--once', action='store_true', help='print one message, then end'),
        arg('--timeout', type=positive_float, default=None, metavar='S',
            help='end after S seconds'),
        arg('-i', '--include-message-info', action='store_true',
            help='print the message info (stamps, sequence numbers) too'),
    )


class _Printer:
    """The subscription callback: selects, filters and prints one message."""

    def __init__(self, options: argparse.Namespace, field: list[str] | None) -> None:
        self.options = options
        self.field = field
        self.limits = {'truncate_length': None if options.full_length
                       else options.truncate_length,
                       'no_arr': options.no_arr, 'no_str': options.no_str}
        expression = options.filter_expr
        # the user's own expression, evaluated as ros2cli does
        self.keep = None if expression is None else (
            lambda m: eval(expression))  # noqa: S307
        self.done = False
        self.error: str | None = None

    def __call__(self, msg, info=None) -> None:
        if self.done:
            return
        for name in self.field or ():
            try:
                msg = getattr(msg, name)
            except AttributeError as error:
                self.error, self.done = f"Invalid field '{'.'.join(self.field)}': {error}", True
                return
        if self.keep is not None and not self.keep(msg):
            return
        self.done = self.options.once
        self._print(msg, info)

    def _print(self, msg, info) -> None:
        import yaml

        from ros2_pip.message import message_to_csv, message_to_yaml

        options = self.options
        if not hasattr(msg, 'get_fields_and_field_types'):  # raw bytes, or a plain field
            if options.include_message_info:
                print(f'---Got new message, message info:---\n{info}\n---Message data:---')
            print(msg, end='\n---\n')
        elif options.csv:
            line = message_to_csv(msg, **self.limits)
            if options.include_message_info:
                line = ','.join([*(str(v) for v in info.values()), line])
            print(line)
        else:
            if options.include_message_info:
                print(yaml.dump(info), end='---\n')
            print(message_to_yaml(msg, flow_style=options.flow_style, **self.limits),
                  end='---\n')


def _check_field(cls, field: list[str], text: str) -> None:
    """Fail before subscribing when ``field`` is not a path of fields of ``cls``."""
    from ros2_pip.message import NO_SUCH_MESSAGE, get_message

    for i, name in enumerate(field):
        types = cls.get_fields_and_field_types() if cls is not None else {}
        if cls is not None and name not in types:
            raise RuntimeError(f"Invalid field '{text}': '{cls.__name__}' object has no "
                               f"attribute '{name}'")
        if cls is None or i + 1 == len(field):
            return
        try:
            cls = get_message(types[name])
        except NO_SUCH_MESSAGE:
            cls = None  # not a message: a later part fails on the first message


def main(options: argparse.Namespace) -> None:
    """Subscribe and print until ``--once``, ``--timeout`` or Ctrl-C."""
    from ros2_pip.qos import subscription_profile

    field = None
    if options.field is not None:
        field = [part for part in options.field.split('.') if part]
        if not field:
            raise RuntimeError(f"Invalid field value '{options.field}'")
    # The EventsExecutor cannot hand a message info to a callback (SystemError in these
    # wheels): -i spins the SingleThreadedExecutor.
    with open_view(options, events=not options.include_message_info) as view:
        topic = expanded_name(view, options.topic_name)
        wait_for_publisher(view, topic, options)
        profile = subscription_profile(options, view.node.get_publishers_info_by_topic(topic))
        if options.message_type is not None:
            cls = given_class(options.message_type)
        else:
            cls = topic_class(view, topic, options.topic_name)
            if cls is None:
                print(f'WARNING: topic [{options.topic_name}] does not appear to be '
                      'published yet')
                raise RuntimeError('Could not determine the type for the passed topic')
        if field is not None and not options.raw:
            _check_field(cls, field, options.field)
        printer = _Printer(options, field)
        # rclpy hands the message info to a callback that takes two arguments
        callback = ((lambda msg, info: printer(msg, info)) if options.include_message_info
                    else printer)
        view.node.create_subscription(cls, topic, callback, profile, raw=options.raw)
        end = None if options.timeout is None else time.monotonic() + options.timeout
        with deferred_interrupt() as interrupted:
            while view.context.ok() and not printer.done and not interrupted:
                if end is not None and time.monotonic() >= end:
                    break
                view.spin_once(0.1)
        if printer.error:
            raise RuntimeError(printer.error)
