"""What ``topic echo|hz|pub`` share: a node of their own, the topic's name and type, Ctrl-C.

These verbs subscribe or publish, so they cannot ask the daemon: their own participant must
discover the publishers itself (``ros2_pip.view``: it is replaced while it sees nothing).
"""

from __future__ import annotations

import argparse
import contextlib
import signal
from collections.abc import Iterator

__all__ = ['WAIT', 'deferred_interrupt', 'expanded_name', 'open_view', 'topic_class',
           'wait_for_publisher']

WAIT = 5.0  # [s] default wait for the topic's first publisher (--spin-time)


def open_view(args: argparse.Namespace, *, events: bool = False, name: str | None = None):
    """Open the verb's own view of the graph (an EventsExecutor with ``events``)."""
    from ros2_pip.view import GraphView

    return GraphView(name=name, use_sim_time=args.use_sim_time, rediscover=True,
                     events=events)


def expanded_name(view, topic: str) -> str:
    """``topic`` made absolute in the view node's namespace; RuntimeError if invalid."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        full = expand_topic_name(topic, view.node.get_name(), view.node.get_namespace())
        validate_full_topic_name(full)
    except (ValueError, InvalidTopicNameException) as error:
        raise RuntimeError(str(error)) from None
    return full


def wait_for_publisher(view, topic: str, args: argparse.Namespace) -> bool:
    """Wait until ``topic`` has a publisher, ``--spin-time`` s at most (default 5)."""
    wait = WAIT if args.spin_time is None else args.spin_time
    return view.wait(lambda: view.node.count_publishers(topic) > 0, wait)


def topic_class(view, topic: str, shown: str):
    """Return the message class of ``topic`` as the graph has it; None if it has no type.

    Raises
    ------
    RuntimeError
        The topic has several types, or its type cannot be imported.
    """
    from ros2_pip.message import NO_SUCH_MESSAGE, get_message

    types = [t for name, t in view.node.get_topic_names_and_types() if name == topic]
    if not types:
        return None
    if len(types[0]) > 1:
        raise RuntimeError(f"Cannot echo topic '{shown}', as it contains more than one type: "
                           f"[{', '.join(types[0])}]")
    try:
        return get_message(types[0][0])
    except NO_SUCH_MESSAGE:
        raise RuntimeError(f"The message type '{types[0][0]}' is invalid") from None


def given_class(message_type: str):
    """Return the class named on the command line; RuntimeError as ros2cli words it."""
    from ros2_pip.message import NO_SUCH_MESSAGE, get_message

    try:
        return get_message(message_type)
    except NO_SUCH_MESSAGE:
        raise RuntimeError('The passed message type is invalid') from None


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[list[int]]:
    """While spinning, Ctrl-C only sets a flag (the yielded list); after it, KeyboardInterrupt.

    Raised inside a subscription callback, the KeyboardInterrupt is caught by the
    EventsExecutor, which logs "[FATAL] Exception in 'subscriptions' callback" with a trace
    (at 2 kHz most Ctrl-Cs land there: ``tests/cli/test_ros2_topic.py``); the loop ends on
    the flag instead, and the command ends with status 2 (``ros2_pip.cli``).
    """
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: caught.append(signum))
    try:
        yield caught
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler if previous is None
                      else previous)
    if caught:
        raise KeyboardInterrupt
