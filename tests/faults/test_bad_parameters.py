"""Bad values for every settable parameter of every node: rejected, named, nothing changes.

The parameters are enumerated from each running node (``list_parameters`` and
``describe_parameter``), so a parameter added later is tried too, and one that its node's
schema does not declare fails the test instead of going untested. For each one the suite
tries NaN, +-inf, a wrong type, absurd magnitudes, and values just outside every bound of the
declared rule (an open bound itself, e.g. J_r = 0) for doubles, out-of-range and wrong-type
integers, unknown choices (strings), wrong types (bools); read-only parameters are tried with
a valid-looking value.
Every try must be refused with a reason that names the parameter, the values in force must
not change, and the node's topic must keep coming.
"""

from __future__ import annotations

import math

from mrfob_control.controller_node import ControllerNode
from mrfob_control.schemas import CONTROLLER, REFERENCE
from mrfob_control.reference_node import ReferenceNode
from mrfob_interfaces.msg import ActuatorState, ControllerState, EnvironmentState, \
    TorqueReference
from mrfob_sim.actuator_node import ActuatorNode
from mrfob_sim.arm_schemas import ARM, OUTER_LOOP
from mrfob_sim.environment_node import EnvironmentNode
from mrfob_sim.schemas import ACTUATOR, ENVIRONMENT
from mrfob_control.ros.timing import state_qos
from mrfob_tools.bag import BagWriter
from mrfob_tools.record_node import RecordNode
import pytest
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile

QOS = state_qos('realtime')

# Every node's parameters come from its schema; the bad values below are derived from each
# declared rule (just outside each bound, an open bound itself), so a new parameter is tried
# without being listed here. That the rules say what the physics says is
# tests/control/test_schemas.py.
SCHEMAS = {'actuator': ACTUATOR, 'environment': ENVIRONMENT, 'controller': CONTROLLER,
           'reference': REFERENCE, 'arm': ARM, 'outer_loop': OUTER_LOOP}
# rclpy's own parameter on every node; the recorder declares nothing else.
NOT_IN_SCHEMA = {'use_sim_time'}
# Node-specific bad values beyond the generic ones: (parameter, value, word the reason needs).
SPECIAL = {
    'controller': [('J_r', 0.1, 'Lemma 1'),  # J_r < J_m = 0.14 breaks passivity
                   ('J_r', 0.139, 'Lemma 1'),
                   ('omega_q', 1e6, 'pole at z'),  # its sampled loop diverges (200 Hz here)
                   ('D', 50.0, 'pole at z'),
                   ('mode', 'pid', 'not one of'), ('mode', 'MRFOB', 'not one of'),
                   ('velocity', 'guess', 'velocity'),
                   ('derivative_on', 'Measurement', 'not one of')],
    'environment': [('damping', 'critical', 'not one of')],
    'reference': [('profile', 'sawtooth', 'sawtooth')],
}
GENERIC_STRINGS = ('bogus', '', "'; rm -rf / #")


def _nodes(ros, tmp_path):
    """Build the five nodes in realtime mode (slow rates: about parameters, not timing)."""
    rate = [Parameter('rate_hz', value=200.0)]
    writer = BagWriter(tmp_path / 'bag').open()
    return {
        'actuator': (ros.add(ActuatorNode(context=ros.context, parameter_overrides=rate)),
                     'actuator_state', ActuatorState),
        'environment': (ros.add(EnvironmentNode(context=ros.context,
                                                parameter_overrides=rate)),
                        'environment_state', EnvironmentState),
        'controller': (ros.add(ControllerNode(context=ros.context, parameter_overrides=rate)),
                       'controller_state', ControllerState),
        'reference': (ros.add(ReferenceNode(context=ros.context,
                                            parameter_overrides=[Parameter('rate_hz',
                                                                           value=100.0)])),
                      'tau_ref', TorqueReference),
        'mrfob_recorder': (ros.add(RecordNode(writer, context=ros.context,
                                              discovery_period=0.2)),
                           '/parameter_events', ParameterEvent),
    }


def _outside(bounds):
    """Values that break a rule at its bounds: just below/above, and an open bound itself."""
    if bounds.lower is not None:
        lo = bounds.lower
        yield lo - max(1.0, abs(lo)), ''
        yield lo - 1e-12 * max(1.0, abs(lo)), ''
        if bounds.lower_open:
            yield lo, ''
    if bounds.upper is not None:
        hi = bounds.upper
        yield hi + max(1.0, abs(hi)), ''
        if bounds.upper_open:
            yield hi, ''


def _bad_values(node_name: str, name: str, descriptor, current):
    """Yield (value, word the reason must contain besides the name) for one parameter."""
    if descriptor.read_only:
        # Even the value it has is refused: read-only means not settable at all.
        yield (current if current is not None else 1.0), 'read-only'
        return
    kind = descriptor.type
    spec = SCHEMAS[node_name][name] if node_name in SCHEMAS and name not in NOT_IN_SCHEMA \
        else None
    assert spec is not None or name in NOT_IN_SCHEMA, \
        f'{node_name}.{name}: settable parameter not declared in the node schema'
    bounds = spec.bounds if spec is not None else None
    if kind == ParameterType.PARAMETER_DOUBLE:
        assert bounds is not None, f'{node_name}.{name}: settable double without a rule'
        for v in (math.nan, math.inf, -math.inf, 1e300, -1e300):
            if not (v == math.inf and bounds.allow_inf):  # inf: 'no limit', a valid value
                yield v, ''
        yield 'fast', 'type'
        yield True, 'type'
        yield [1.0], 'type'
        yield from _outside(bounds)
    elif kind == ParameterType.PARAMETER_INTEGER:
        assert bounds is not None, f'{node_name}.{name}: settable integer without a rule'
        yield from ((int(v), w) for v, w in _outside(bounds) if v == int(v))
        yield -2**40, ''
        yield 2**62, ''
        yield 2.5, 'type'
        yield 'four', 'type'
    elif kind == ParameterType.PARAMETER_STRING:
        for v in GENERIC_STRINGS:
            yield v, ''
        yield 1.0, 'type'
    elif kind == ParameterType.PARAMETER_BOOL:
        yield 'yes', 'type'
        yield 1, 'type'
        yield 0.0, 'type'
    elif kind == ParameterType.PARAMETER_DOUBLE_ARRAY:
        assert bounds is not None, f'{node_name}.{name}: settable array without a rule'
        for v in (math.nan, math.inf, -math.inf, 1e300):
            yield Parameter(name, Parameter.Type.DOUBLE_ARRAY, [1.0, v]), ''
        for v, word in _outside(bounds):
            yield Parameter(name, Parameter.Type.DOUBLE_ARRAY, [v]), word
        yield Parameter(name, Parameter.Type.DOUBLE_ARRAY, []), ''
        yield 'fast', 'type'
        yield 1.0, 'type'
    else:  # anything else: no settable one exists today
        pytest.fail(f'{node_name}.{name}: settable parameter of type {kind} has no bad values')


def _snapshot(node):
    values = {n: node._parameters[n].value for n in node._parameters}  # unset ones: None
    in_force = {'actuator': lambda: (node.tau_max, node.command_timeout,
                                     getattr(node, 'environment_timeout', None),
                                     node.lockstep_resend, node.lockstep_timeout),
                'environment': lambda: node.sim.active(node.period),
                'controller': lambda: (list(node.core.params), node.stale_periods),
                'reference': lambda: node._profile,
                'arm': lambda: (list(node.arm.tau_max), node.arm.surface_params,
                                node.command_timeout, node.catch_up_limit,
                                node.lockstep_resend, node.lockstep_timeout),
                'outer_loop': lambda: (node.push, node.loop.hold),
                'mrfob_recorder': lambda: None}[node.get_name()]()
    return repr(values), repr(in_force)


@pytest.fixture(scope='module')
def tally():
    counts = {}
    yield counts
    tried = sum(t for t, _ in counts.values())
    rejected = sum(r for _, r in counts.values())
    print(f'\nbad parameters, all nodes: tried {tried}, rejected {rejected}')


def _try_every_bad_value(nodes, tally) -> list[str]:
    """Set every bad value of every parameter of ``nodes``; return the failures."""
    failures = []
    for key, (node, _, _) in nodes.items():
        tried = rejected = unnamed = 0
        names = sorted(node._parameters)
        assert names == sorted(p for p in node.list_parameters([], 0).names)
        for name in names:
            descriptor = node.describe_parameter(name)
            current = node._parameters[name].value
            tries = list(_bad_values(key, name, descriptor, current))
            tries += [(v, w) for n, v, w in SPECIAL.get(key, []) if n == name]
            for value, word in tries:
                before = _snapshot(node)
                tried += 1
                p = value if isinstance(value, Parameter) else Parameter(name, value=value)
                result = node.set_parameters([p])[0]
                after = _snapshot(node)
                # rclpy's type check does not name the parameter (its text is pinned by
                # tests/cli as ros2cli prints it); the name is the one in the request.
                named = name in result.reason or result.reason.startswith(
                    'Wrong parameter type, expected ')
                ok = (not result.successful and named
                      and word.lower() in result.reason.lower() and before == after)
                unnamed += not result.successful and name not in result.reason
                rejected += not result.successful
                if not ok:
                    failures.append(f'{key}.{name} = {value!r}: successful='
                                    f'{result.successful}, reason={result.reason!r}, '
                                    f'unchanged={before == after}')
        tally[key] = (tried, rejected)
        print(f'{key}: {len(names)} parameters, {tried} bad values tried, {rejected} rejected '
              f'({rejected - unnamed} naming the parameter, {unnamed} with rclpy'
              "'s type reason)")
    return failures


def test_every_bad_parameter_of_every_node_is_rejected_and_named(ros, tmp_path, tally):
    """Every bad value is refused naming its parameter; nothing in force changes; topics go on."""
    nodes = _nodes(ros, tmp_path)
    received = {key: ros.probe(topic, cls, QOS if topic != '/parameter_events'
                               else QoSProfile(depth=100), name=f'probe_{key}')
                for key, (_, topic, cls) in nodes.items()}
    failures = _try_every_bad_value(nodes, tally)
    assert not failures, '\n'.join(failures)
    assert all(t == r for t, r in tally.values())
    # Node topics keep coming after all the rejected sets (the recorder: a set that works is
    # published on /parameter_events, which it records).
    counts = {k: len(v) for k, v in received.items()}
    assert nodes['controller'][0].set_parameters([Parameter('P', value=4.0)])[0].successful
    assert ros.spin_until(lambda: all(len(received[k]) >= counts[k] + 3 for k in counts
                                      if k != 'mrfob_recorder'), timeout=20.0)
    assert ros.spin_until(
        lambda: nodes['mrfob_recorder'][0].counters.get('/parameter_events')
        and nodes['mrfob_recorder'][0].counters['/parameter_events'].written >= 1, 20.0)
    assert sum(t for t, _ in tally.values()) >= 250


def test_every_bad_parameter_of_the_arms_nodes_is_rejected_and_named(ros, tally):
    """The arm and its outer loop: every bad value refused, named; both keep publishing."""
    from mrfob_sim.arm_node import ArmNode
    from mrfob_sim.outer_loop_node import OuterLoopNode
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    rate = [Parameter('rate_hz', value=200.0)]
    arm = ros.add(ArmNode(context=ros.context, parameter_overrides=[
        *rate, Parameter('h', value=2.5e-3)]))
    loop = ros.add(OuterLoopNode(context=ros.context, parameter_overrides=rate))
    nodes = {'arm': (arm, 'joint_states', JointState),
             'outer_loop': (loop, 'controller/reference', Float64MultiArray)}
    received = {key: ros.probe(topic, cls, QOS, name=f'probe_{key}')
                for key, (_, topic, cls) in nodes.items()}
    local = {}
    failures = _try_every_bad_value(nodes, local)
    assert not failures, '\n'.join(failures)
    assert all(t == r for t, r in local.values()) and sum(t for t, _ in local.values()) >= 250
    tally.update(local)
    counts = {k: len(v) for k, v in received.items()}
    assert ros.spin_until(lambda: all(len(received[k]) >= counts[k] + 3 for k in counts),
                          timeout=20.0)


def test_bad_values_over_the_parameter_service_are_refused_with_the_name(ros):
    """Over the parameter service bad values are refused with the name; J_r stays in force."""
    ctl = ros.add(ControllerNode(context=ros.context,
                                 parameter_overrides=[Parameter('rate_hz', value=200.0)]))
    states = ros.probe('controller_state', ControllerState, QOS)
    client_node = ros.add(rclpy_node(ros, 'param_client'))
    client = AsyncParameterClient(client_node, 'controller')
    assert ros.spin_until(lambda: client.services_are_ready(), timeout=20.0)
    bad = [Parameter('J_r', value=math.nan), Parameter('J_r', value=0.05),
           Parameter('omega_q', value='fast'), Parameter('mode', value='pid'),
           Parameter('J_m', value=0.3)]
    results = []
    for p in bad:
        future = client.set_parameters([p])
        assert ros.spin_until(future.done, timeout=20.0)
        results.append(future.result().results[0])
    print(f'parameter service: tried {len(bad)}, rejected '
          f'{sum(not r.successful for r in results)}')
    for p, r in zip(bad, results, strict=True):
        assert not r.successful, p.name
        assert p.name in r.reason or r.reason.startswith('Wrong parameter type'), r.reason
    assert ctl.core.params[0].J_r == pytest.approx(0.154)
    n = len(states)
    assert ros.spin_until(lambda: len(states) >= n + 5, timeout=20.0)
    assert all(m.j_r == pytest.approx(0.154) for _, m in states)


def rclpy_node(ros, name):
    from rclpy.node import Node
    return Node(name, context=ros.context)


@pytest.mark.parametrize('cls, name, bad', [
    (ActuatorNode, 'actuator', Parameter('rate_hz', value=-1.0)),
    (EnvironmentNode, 'environment', Parameter('rate_hz', value=-1.0)),
    (ReferenceNode, 'reference', Parameter('rate_hz', value=-1.0)),
    (ControllerNode, 'controller', Parameter('omega_q', value=1e6)),  # fails in configure
])
def test_a_node_that_fails_to_start_leaves_nothing_in_the_graph(ros, cls, name, bad):
    """A bad start-up value: an error, and neither the node nor its endpoints stay."""
    from rclpy.exceptions import InvalidParameterValueException
    from rclpy.node import Node

    probe = ros.add(Node(f'{name}_start_probe', context=ros.context))
    # A name of its own: nodes of the earlier tests' participants may linger in this one's
    # graph cache after they left (rmw_dds_common's ghost nodes).
    bad_name = f'{name}_bad_start'
    # Kept, as a traceback in a log or a test report keeps the half-built node referenced.
    with pytest.raises((ValueError, InvalidParameterValueException)) as error:
        cls(context=ros.context, parameter_overrides=[bad],
            cli_args=['--ros-args', '-r', f'__node:={bad_name}'])
    assert error.value is not None
    assert ros.spin_until(lambda: f'{name}_start_probe' in probe.get_node_names()
                          and bad_name not in probe.get_node_names(), 30.0), \
        probe.get_node_names()
    assert not any(n.endswith(('_state', 'tau_ref', 'tau_m_cmd')) for n, _ in
                   probe.get_topic_names_and_types() if probe.count_publishers(n)), \
        probe.get_topic_names_and_types()
