"""``ros2 topic pub TOPIC TYPE [VALUES]``: publish a message once, N times or at a rate.

VALUES is YAML (``{tau_ref: 0.7}``); ``header: auto`` and a Time field ``now`` are stamped
each time the message goes out. With ``--once`` or ``--times`` the verb first waits for a
matching subscription (``-w N``: for N of them), so that the messages reach someone.
"""

from __future__ import annotations

import argparse
import sys
import time

from ros2_pip.options import OWN_NODE, Exclusive, arg, nonnegative_int, positive_float
from ros2_pip.own_node import deferred_interrupt, given_class, open_view

__all__ = ['args', 'main']

CHECK_PERIOD = 0.1  # [s] how often the subscriptions are counted while waiting for them


def args() -> tuple:
    """Return the arguments of ``topic pub`` (its QoS choices come from rclpy)."""
    from ros2_pip.qos import qos_args

    return (
        arg('topic_name', help='the topic, e.g. /tau_ref'),
        arg('message_type', help='the message type, e.g. std_msgs/msg/String'),
        Exclusive((
            arg('values', nargs='?', default='{}',
                help="the message's fields in YAML, e.g. '{data: hello}' (default: all "
                     'fields at their defaults)'),
            arg('--stdin', action='store_true', help='read the YAML from standard input'),
        )),
        arg('-r', '--rate', metavar='N', type=positive_float, default=1.0,
            help='messages per second (default: %(default)s)'),
        arg('-p', '--print', metavar='N', type=int, default=1,
            help='print every N-th message published (default: %(default)s; 0: none)'),
        Exclusive((
            arg('-1', '--once', action='store_true', help='publish one message, then end'),
            arg('-t', '--times', type=nonnegative_int, default=0,
                help='publish N messages, then end (default: until Ctrl-C)'),
        )),
        arg('-w', '--wait-matching-subscriptions', type=nonnegative_int, default=None,
            metavar='N',
            help='first wait for N matching subscriptions (default: 1 with --once or '
                 '--times, else 0)'),
        arg('--max-wait-time-secs', type=positive_float, default=None, metavar='S',
            help='give up waiting for the subscriptions after S seconds (default: never)'),
        arg('--keep-alive', metavar='S', type=positive_float, default=0.1,
            help='keep the node S seconds after the last message, for it to go out '
                 '(default: %(default)s)'),
        arg('-n', '--node-name', help='name of the publishing node'),
        *qos_args('publish', 'default'),
        *OWN_NODE,
    )


def _wait_for_subscriptions(view, publisher, wanted: int, max_wait: float | None) -> str | None:
    """Wait for ``wanted`` matches; the error line if ``max_wait`` s pass first."""
    waited = 0.0
    checks = 0
    while publisher.get_subscription_count() < wanted:
        if checks % 10 == 0:  # once per second of waiting
            print(f'Waiting for at least {wanted} matching subscription(s)...')
        if max_wait is not None and waited >= max_wait:
            return (f'Timed out waiting for subscribers: Expected {wanted} subcribers but only '
                    f'got {publisher.get_subscription_count()} subscribers')
        view.wait(lambda: publisher.get_subscription_count() >= wanted, CHECK_PERIOD)
        waited += CHECK_PERIOD
        checks += 1
    return None


def main(options: argparse.Namespace) -> str | None:
    """Publish as asked; None, or the error line."""
    import yaml

    from ros2_pip.message import set_message_fields
    from ros2_pip.qos import profile_from_args

    cls = given_class(options.message_type)
    values = yaml.safe_load(sys.stdin.read() if options.stdin else options.values)
    if not isinstance(values, dict):
        return 'The passed value needs to be a dictionary in YAML format'
    times = 1 if options.once else options.times
    wanted = options.wait_matching_subscriptions
    wanted = int(times != 0) if wanted is None else wanted
    if wanted == 0 and options.max_wait_time_secs is not None:
        return ('--max-wait-time-secs option is only effective with '
                '--wait-matching-subscriptions, --once or --times')
    msg = cls()
    try:
        stamps = set_message_fields(msg, values, expand_header_auto=True, expand_time_now=True)
    except Exception as error:  # noqa: BLE001 (any misfit of the YAML is reported the same)
        return f'Failed to populate field: {error}'
    with open_view(options, name=options.node_name) as view:
        publisher = view.node.create_publisher(cls, options.topic_name,
                                               profile_from_args(options))
        failed = _wait_for_subscriptions(view, publisher, wanted, options.max_wait_time_secs)
        if failed:
            return failed
        print('publisher: beginning loop')
        sent = 0

        def publish() -> None:
            nonlocal sent
            now = view.node.get_clock().now().to_msg()
            for stamp in stamps:
                stamp(now)
            sent += 1
            if options.print and sent % options.print == 0:
                print(f'publishing #{sent}: {msg!r}\n')
            publisher.publish(msg)

        publish()
        if times != 1:
            timer = view.node.create_timer(1.0 / options.rate, publish)
            with deferred_interrupt() as interrupted:
                while (times == 0 or sent < times) and view.context.ok() and not interrupted:
                    view.spin_once(0.1)
            view.node.destroy_timer(timer)
        time.sleep(options.keep_alive)  # for the last message to reach the wire
    return None
