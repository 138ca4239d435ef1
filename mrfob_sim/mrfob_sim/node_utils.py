"""Small rclpy helpers shared by every mrfob node (parameters, QoS, stamps, main loop).

Kept in the lowest package of the stack (mrfob_control and mrfob_tools depend on mrfob_sim) so
that the actuator, environment, controller and reference nodes declare parameters, choose QoS
and spin the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import contextlib
import math
import signal
import sys

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from mrfob_sim.scheduling import (
    MAX_PRIORITY,
    parse_cpu_list,
    SchedulingError,
    set_process_scheduling,
)

__all__ = [
    'MODES',
    'declare_choice',
    'declare_float',
    'declare_int',
    'finite_or_reason',
    'add_named_validator',
    'declare_scheduling',
    'ns_from_stamp',
    'run_node',
    'spin_nodes',
    'state_qos',
    'stamp_from_ns',
]

MODES = ('realtime', 'lockstep')


def declare_float(node: Node, name: str, default: float, description: str,
                  lower: float = -1e9, upper: float = 1e9, read_only: bool = False):
    """Declare a double parameter whose descriptor carries the unit and the range [lower, upper].

    rclpy enforces the range itself and rejects a set outside it with a reason naming the bounds.
    """
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE, description=description, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=float(lower), to_value=float(upper),
                                                 step=0.0)])
    return node.declare_parameter(name, float(default), descriptor).value


def declare_int(node: Node, name: str, default: int, description: str, lower: int = 0,
                upper: int = 2**31 - 1, read_only: bool = False):
    """Declare an integer parameter with its unit in the description and a range."""
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER, description=description, read_only=read_only,
        integer_range=[IntegerRange(from_value=int(lower), to_value=int(upper), step=1)])
    return node.declare_parameter(name, int(default), descriptor).value


def declare_choice(node: Node, name: str, default: str, choices: Sequence[str],
                   description: str, read_only: bool = False):
    """Declare a string parameter restricted (by the node's own validation) to ``choices``."""
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_STRING, description=description, read_only=read_only,
        additional_constraints='one of: ' + ', '.join(choices))
    return node.declare_parameter(name, default, descriptor).value


def finite_or_reason(name: str, value) -> str | None:
    """Return a rejection reason if a numeric parameter value is NaN or infinite, else None.

    rclpy's FloatingPointRange check already refuses NaN and inf for ranged doubles; this covers
    array parameters and anything unranged, so every node calls it in its on-set callback.
    """
    if isinstance(value, float) and not math.isfinite(value):
        return f'{name} = {value} is not a finite number'
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        for v in list(value):
            if isinstance(v, float) and not math.isfinite(v):
                return f'{name} contains {v}, not a finite number'
    return None


def _named(result, names: Sequence[str]):
    if not result.successful and not any(n in result.reason for n in names):
        result.reason = f'{", ".join(names)}: {result.reason}'
    return result


def add_named_validator(node: Node, validate: Callable) -> None:
    """Register ``validate`` as the on-set callback; its rejection reasons name the parameter.

    Issue 7: a rejected parameter's reason names the parameter and the rule; a core
    dataclass may name its field rather than the parameter (``compensation`` for ``mode``),
    so the names of the parameters being set are prefixed where the reason lacks them.
    rclpy's own checks before this callback (range, read-only) name the parameter already,
    except the type check ("Wrong parameter type, expected 'Type.DOUBLE' got 'Type.STRING'"),
    whose text tests/cli pins as ros2cli prints it; it is left as rclpy words it.
    """
    node.add_on_set_parameters_callback(
        lambda parameters: _named(validate(parameters), [p.name for p in parameters]))


def declare_scheduling(node: Node) -> None:
    """Declare ``sched_priority`` and ``cpu_affinity`` and apply them to the node's process.

    Both are read-only (start-up settings) and process-wide (mrfob_sim.scheduling): with
    several nodes in one process, the last one built decides. An invalid request raises
    ValueError (the node does not start); one the OS refuses (no permission for SCHED_FIFO)
    is logged as a warning and the node runs with the default scheduling, as ros2_control's
    controller manager does.
    """
    priority = declare_int(node, 'sched_priority', 0, 'SCHED_FIFO priority of this '
                           'process (all its threads) [1..99]; 0 = leave the default '
                           'scheduler; needs root or CAP_SYS_NICE', 0, MAX_PRIORITY,
                           read_only=True)
    # Default '' (any CPU): rclpy cannot declare an empty integer array, and an unset
    # parameter breaks the node's get_parameters service (ros2 param dump). Dynamic typing so
    # that `-p cpu_affinity:=1` (YAML integer) and `:=[0, 1]` work as well as `:="'0,2-3'"`.
    cpus = node.declare_parameter('cpu_affinity', '', ParameterDescriptor(
        type=ParameterType.PARAMETER_STRING, read_only=True, dynamic_typing=True,
        additional_constraints="CPU list: numbers, ',' and '-' (as taskset -c)",
        description="CPUs this process (all its threads) may run on, as taskset -c takes "
        "them ('1', '0,2-3'); '' = any")).value
    if isinstance(cpus, (int, list, tuple)) or hasattr(cpus, 'tolist'):
        cpus = ','.join(str(c) for c in ([cpus] if isinstance(cpus, int) else list(cpus)))
    if not isinstance(cpus, str):
        msg = f'cpu_affinity = {cpus!r} is not a CPU list such as 1, [0, 1] or "0,2-3"'
        raise ValueError(msg)
    if not priority and not cpus:
        return
    try:
        done = set_process_scheduling(priority, parse_cpu_list(cpus) if cpus else None)
    except SchedulingError as exc:
        node.get_logger().warn(f'sched_priority/cpu_affinity not applied: {exc}')
        return
    node.get_logger().info(f'scheduling: {done}')


def state_qos(mode: str) -> QoSProfile:
    """QoS of the high-rate state topics.

    realtime: best effort, depth 1 — a late sample is worthless, the newest one is what counts.
    lockstep: reliable with some depth — every sample of every step must arrive, in order.
    """
    if mode == 'lockstep':
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def stamp_from_ns(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def ns_from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def spin_nodes(nodes: Sequence[Node], until: Callable[[], bool] | None = None,
               timeout_sec: float = 0.05, context=None) -> None:
    """Spin ``nodes`` on one EventsExecutor until ``until()`` is true or the context shuts down.

    The EventsExecutor is driven by ``spin_once`` in a loop: its blocking ``spin()`` does not
    serve timers or subscriptions in this rclpy build (shared/ROS_ON_PIP.md), and measured on
    this 2-core machine it is the fastest executor rclpy offers (lockstep real-time factor
    several times that of the SingleThreadedExecutor; numbers in the README).
    """
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    try:
        while (context or rclpy.get_default_context()).ok() and not (until and until()):
            executor.spin_once(timeout_sec=timeout_sec)
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown()


@contextlib.contextmanager
def stop_signals(args=None) -> Iterator[list[int]]:
    """``rclpy.init`` with SIGINT/SIGTERM only recorded; yields the list they are appended to.

    rclpy's own handlers raise KeyboardInterrupt wherever the main thread is, which is mostly
    inside a callback: the EventsExecutor then logs "[FATAL] Exception in 'timers' callback"
    with a half-finished publish on every other Ctrl-C. Recording the signal lets the spin loop
    end between callbacks instead. On exit further signals are ignored: Ctrl-C reaches the
    whole process group and `ros2 run` forwards it once more, and clean-up must finish.
    """
    received: list[int] = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: received.append(signum))
    try:
        yield received
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def run_node(factory: Callable[[], Node], args=None) -> None:
    """Run a node as a ``main``: init, spin until Ctrl-C or shutdown, clean up quietly."""
    with stop_signals(args) as stop:
        _run_node(factory, stop)


def _run_node(factory: Callable[[], Node], stop: list[int]) -> None:
    node = None
    try:
        node = factory()
        # A lockstep actuator with a duration ends the run: its process then exits (status 0).
        spin_nodes([node], until=lambda: bool(stop) or getattr(node, 'finished', False))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterValueException) as exc:
        # Invalid configuration (parameters, presets, a start value out of its range): one
        # line naming it, no traceback.
        print(f'error: {exc}', file=sys.stderr)
        raise SystemExit(2) from None
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
