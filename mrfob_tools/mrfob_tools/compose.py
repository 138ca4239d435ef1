"""``ros2 run mrfob_tools compose [NODE ...] [--record DIR]``: several nodes in one process.

ROS 2's composition, the rclpy way: rclpy has no component container, so this executable is
one, for the project's own nodes (``actuator``, ``environment``, ``arm``, ``outer_loop`` of
mrfob_sim; ``controller``, ``reference`` of mrfob_control; default the four of the one-joint
presets, actuator, environment, controller, reference), built in one process on one context
and spun on one EventsExecutor (:func:`mrfob_control.ros.runner.spin_nodes`), where they share one
real-time schedule (:mod:`mrfob_control.ros.realtime`) and the actuator and environment
integrate one plant (:mod:`mrfob_sim.plant_link`). Each node keeps its name, topics,
parameters (``--ros-args --params-file``: the sections named after each node), ``ros2 param
set``, lifecycle, /diagnostics and fail-safe behaviour as when it runs alone; remap one node
with ``-r <node>:<from>:=<to>``. One default differs: a controller composed with its plant
ticks on each state (``trigger = state``, :func:`composed_defaults`) unless told otherwise.

``--record DIR`` adds the recorder (:mod:`mrfob_tools.record_node`) to the same process. It
subscribes to the composed nodes' topics before they publish anything, so the bag holds every
message from the first; it also records what other processes publish, as it would alone.

Once every node is built one line says so (``compose: 4 nodes up (...)``); Ctrl-C or SIGTERM
stops the nodes (the controller sends 0 N m), then the recorder closes the bag and prints its
counters. A lockstep plant (the actuator or the arm) with a ``duration`` ends the run (exit
status 0). Exit status 2:
bad arguments or an invalid parameter (one line).
"""

from __future__ import annotations

from collections.abc import Sequence
import importlib
import sys

from mrfob_tools.cli import CommandParser, report_error

__all__ = ['DEFAULT_NODES', 'NODES', 'PLANTS', 'build_nodes', 'composed_defaults', 'main']

# name -> (module, class), in the order they are built: the plants, which start a lockstep
# run, last.
NODES = {
    'controller': ('mrfob_control.controller_node', 'ControllerNode'),
    'reference': ('mrfob_control.reference_node', 'ReferenceNode'),
    'outer_loop': ('mrfob_sim.outer_loop_node', 'OuterLoopNode'),
    'environment': ('mrfob_sim.environment_node', 'EnvironmentNode'),
    'actuator': ('mrfob_sim.actuator_node', 'ActuatorNode'),
    'arm': ('mrfob_sim.arm_node', 'ArmNode'),
}
DEFAULT_NODES = ('controller', 'reference', 'environment', 'actuator')
PLANTS = ('actuator', 'arm')  # a lockstep plant with a duration ends the run


def composed_defaults(names: Sequence[str]) -> dict[str, dict]:
    """Return the defaults that differ when the nodes ``names`` share one process.

    A controller beside its plant ticks on each state (``trigger = state``): on the shared
    timer it would compute from the state of the period before, and its command would wait a
    further period for the plant's next tick (two periods from measurement to torque instead
    of one). Apart, over the network, the timer keeps the paper's fixed-rate sampled loop.
    """
    if 'controller' in names and any(p in names for p in PLANTS):
        return {'controller': {'trigger': 'state'}}
    return {}


def build_nodes(names: Sequence[str], context=None, overrides=None) -> list:
    """Build the nodes ``names`` (keys of :data:`NODES`) in build order; return them.

    ``overrides`` maps a name to extra rclpy Parameters; the defaults of
    :func:`composed_defaults` apply where the command line and params files give no value.
    Nodes already built are destroyed if a later one fails (the exception propagates).
    """
    nodes = []
    defaults = composed_defaults(names)
    try:
        for name in (n for n in NODES if n in names):
            module, cls = NODES[name]
            node_cls = getattr(importlib.import_module(module), cls)
            extra = {'defaults': defaults[name]} if name in defaults else {}
            nodes.append(node_cls(context=context, **extra,
                                  parameter_overrides=list((overrides or {}).get(name, []))))
    except BaseException:
        for node in reversed(nodes):
            node.destroy_node()
        raise
    return nodes


def _parser() -> CommandParser:
    p = CommandParser(prog='compose', description="Run several of the project's nodes in one "
                      'process on one executor (ROS 2 composition, the rclpy way).')
    p.add_argument('nodes', nargs='*', metavar='NODE',
                   help=f'nodes to compose, of {", ".join(NODES)} (default: '
                        f'{", ".join(DEFAULT_NODES)})')
    p.add_argument('--record', default=None, metavar='DIR',
                   help='also record into this new bag directory (in this process)')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the composed nodes until Ctrl-C, SIGTERM or the end of a lockstep run."""
    from rclpy.utilities import remove_ros_args

    args = sys.argv if argv is None else ['compose', *argv]
    parser = _parser()
    opts = parser.parse_args(remove_ros_args(args)[1:])
    unknown = [n for n in opts.nodes if n not in NODES]
    if unknown:
        parser.error(f'unknown node {unknown[0]!r} (nodes: {", ".join(NODES)})')
    names = list(dict.fromkeys(opts.nodes or DEFAULT_NODES))
    writer = None
    if opts.record is not None:
        from mrfob_tools.bag import BagWriter
        from mrfob_tools.bag.errors import BagError

        try:
            writer = BagWriter(opts.record, storage='mcap').open()
        except BagError as exc:
            return report_error('compose', exc, 2)
    from mrfob_control.ros.runner import stop_signals

    with stop_signals(args) as stop:
        return _run(names, writer, stop)


def _run(names: list[str], writer, stop: list[int]) -> int:
    import rclpy
    from rclpy.exceptions import InvalidParameterValueException
    from rclpy.parameter import Parameter

    from mrfob_control.ros.runner import spin_nodes

    nodes, recorder = [], None
    status = 0
    try:
        try:
            nodes = build_nodes(names)
        except (ValueError, InvalidParameterValueException) as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
        if writer is not None:
            from mrfob_tools.record_node import RecordNode

            lockstep = any(getattr(n, 'timing', '') == 'lockstep' for n in nodes)
            # The composed nodes' topics are in the graph already (local endpoints): the
            # recorder subscribes to them now, before the first message.
            recorder = RecordNode(writer, parameter_overrides=[
                Parameter('use_sim_time', value=True)] if lockstep else [])
        timing = ', '.join(sorted({getattr(n, 'timing', '?') for n in nodes}))
        built = ', '.join(n.get_name() for n in nodes)
        print(f'compose: {len(nodes)} nodes up ({timing}: {built})'
              + (f', recording to {writer.path}' if writer is not None else '')
              + '; Ctrl-C to stop', flush=True)
        plant = next((n for n in nodes if n.get_name() in PLANTS), None)
        spin_nodes([*nodes, *([recorder] if recorder else [])],
                   until=lambda: bool(stop) or bool(plant and plant.finished))
    except KeyboardInterrupt:
        pass
    finally:
        for node in reversed(nodes):
            node.destroy_node()
        if recorder is not None:
            recorder.close()
            print(recorder.summary(), flush=True)
            recorder.destroy_node()
        elif writer is not None:
            writer.close()
        rclpy.try_shutdown()
    return status


def entry() -> None:
    """Console entry point: quiet signals during the imports, then :func:`main`."""
    from mrfob_control.ros.entry import launch

    launch('mrfob_tools.compose')  # exits with main()'s status


if __name__ == '__main__':
    sys.exit(main())
