"""Cost of a message on the wire: rclpy's conversion against mrfob_control.ros.wire's raw CDR.

Prints figures, never asserts. Run from the repository root:
    export ROS_DOMAIN_ID=87 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    scripts/in_env python benchmarks/bench_wire.py [--n 20000]

Two tables, each measured side by side in this one run (medians of 5 rounds of ``--n``):

- conversion alone, per message type the nodes exchange at 2 kHz: rclpy's
  ``serialize_message`` / ``deserialize_message`` (the conversion rclpy's publish and take do
  in C through Python attribute calls) against ``Codec.encode`` / ``Codec.decode``;
- one publish and take in one process (a publisher and a best-effort subscription on one
  node, an EventsExecutor driven by ``spin_once``, the stack's own set-up): the message path
  (``publish(msg)``, a subscription that builds the message) against the raw path
  (``publish(codec.encode(msg))``, a ``raw=True`` subscription decoded by the codec).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time


def _per_call_us(f, n: int) -> float:
    """Median over 5 rounds of the time per call of ``f`` [us]."""
    rounds = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        rounds.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(rounds)


def conversion_table(types, n: int) -> None:
    from mrfob_control.ros.wire import codec_for
    from rclpy.serialization import deserialize_message, serialize_message

    print(f'{"conversion [us per message]":28s} {"rclpy ser":>9s} {"encode":>7s} '
          f'{"rclpy deser":>11s} {"decode":>7s}')
    for msg_type in types:
        codec, msg = codec_for(msg_type), msg_type()
        if hasattr(msg, 'mode'):
            msg.mode = 'mrfob'  # what the controller sends
        data = serialize_message(msg)
        calls = [lambda m=msg: serialize_message(m), lambda c=codec, m=msg: c.encode(m),
                 lambda d=data, t=msg_type: deserialize_message(d, t),
                 lambda c=codec, d=data: c.decode(d)]
        figures = [_per_call_us(f, n) for f in calls]
        print(f'{msg_type.__name__:28s} {figures[0]:9.2f} {figures[1]:7.2f} '
              f'{figures[2]:11.2f} {figures[3]:7.2f}')


def round_trip_table(types, n: int) -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mrfob_control.ros.wire import codec_for

    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('bench_wire', context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    print(f'\n{"publish + take [us per message]":32s} {"message":>8s} {"raw + codec":>12s} '
          f'{"ratio":>6s}')
    try:
        for msg_type in types:
            codec, msg = codec_for(msg_type), msg_type()
            figures = []
            for raw in (False, True):
                got = [0]
                decode = codec.decode

                def take(m, raw=raw, decode=decode, got=got):
                    if raw:
                        decode(m)
                    got[0] += 1

                topic = f'bench_wire_{msg_type.__name__}_{int(raw)}'
                pub = node.create_publisher(msg_type, topic, qos)
                sub = node.create_subscription(msg_type, topic, take, qos, raw=raw)
                deadline = time.monotonic() + 5.0
                while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=0.01)

                def once(raw=raw, pub=pub, codec=codec, msg=msg):
                    pub.publish(codec.encode(msg) if raw else msg)
                    executor.spin_once(timeout_sec=0.1)

                figures.append(_per_call_us(once, n))
                node.destroy_subscription(sub)
                node.destroy_publisher(pub)
            print(f'{msg_type.__name__:32s} {figures[0]:8.2f} {figures[1]:12.2f} '
                  f'{figures[1] / figures[0]:6.2f}')
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--n', type=int, default=20000, help='calls per round (5 rounds)')
    args = parser.parse_args(argv)
    from mrfob_interfaces.msg import (
        ActuatorState,
        ControllerState,
        EnvironmentState,
        SimGroundTruth,
        TorqueCommand,
        TorqueReference,
    )
    from rosgraph_msgs.msg import Clock

    types = [ActuatorState, ControllerState, EnvironmentState, SimGroundTruth, TorqueCommand,
             TorqueReference, Clock]
    conversion_table(types, args.n)
    round_trip_table(types, max(args.n // 4, 100))
    return 0


if __name__ == '__main__':
    sys.exit(main())
