"""``ros2 param list|get|set|describe|dump|load`` over the rcl_interfaces parameter services.

Copied from ros2cli 0.32 (Jazzy), ``ros2param/verb/{list,get,set,describe,dump,load}.py`` and
``ros2param/api/__init__.py``: argument names and help, ``--timeout N`` [s, int, default 1] to
wait for the node (get, set, describe, dump, load; ``list`` has none), ``Node not found``
(exit status 1), get's ``<Type> value is: <v>`` / ``--hide-type``, ``Parameter not set``
(exit 1), set's ``Set parameter successful`` (stdout) / ``Setting parameter failed: <reason>``
(stderr; exit status 0 as in ros2cli, which never turns a rejection into a failure status),
value typing by ``rclpy.parameter.get_parameter_value`` (YAML), describe's layout, dump's
``yaml.dump({<full node name>: {'ros__parameters': {...}}}, default_flow_style=False)`` on
stdout, load's ``Set parameter <name> successful`` / ``Set parameter <name> failed: <reason>``
with ``/**`` wildcard keys used unless ``--no-use-wildcard``. The services are reached through
``rclpy.parameter_client.AsyncParameterClient``.

Deviations from ros2cli: no daemon (see ``ros2_pip.node``); a command about one node waits
for it once, for ``max(--spin-time, --timeout)`` seconds (``--spin-time`` of a targeted wait:
5 s by default), and goes on as soon as the node or its
parameter services are visible (ros2cli spins the whole ``--spin-time`` and then waits up to
``--timeout`` more for the node name), so ``Node not found`` comes after the discovery bound of
``ros2_pip.node`` (5 s by default) and an existing node answers without a fixed wait; the
parameter client is created before that wait and reused by every call of the command, so the
server has matched it by the time the first request goes out; the 5 s wait for the parameter
services really is 5 s (ros2cli's ``busy_wait_client`` subtracts the elapsed time with the
wrong sign, so its limit grows instead of shrinking); a request without an answer is sent
again every 1 s and the command fails after 10 s (ros2cli waits forever); ``list`` skips this
command's own hidden node when ``--include-hidden-nodes`` is given (it has no parameter
services). Left out: the ``delete`` verb and ros2cli's argcomplete completers.
"""

from __future__ import annotations

import argparse
import re
import sys
import time

import yaml

from ros2_pip.node import (
    DirectNode,
    add_arguments as add_node_arguments,
    get_absolute_node_name,
    get_node_names,
    node_is_visible,
    parse_node_name,
)

__all__ = [
    'DESCRIPTION',
    'add_arguments',
    'call_describe_parameters',
    'call_get_parameters',
    'call_list_parameters',
    'call_set_parameters',
    'get_parameter_type_string',
    'get_value',
    'load_parameter_file',
]

DESCRIPTION = 'Various param related sub-commands'
SERVICE_WAIT_TIMEOUT = 5.0  # [s] ros2param.api.busy_wait_client
SERVICE_RESEND = 1.0  # [s] without an answer, send the request again
SERVICE_CALL_TIMEOUT = 10.0  # [s] then give up with an error (ros2cli waits forever)
PARAMETER_SEPARATOR_STRING = '.'  # rclpy.parameter.PARAMETER_SEPARATOR_STRING


# --------------------------------------------------------------------------- api


def get_value(*, parameter_value):
    """Python value of a ``rcl_interfaces/msg/ParameterValue`` (``None`` if not set)."""
    from rclpy.parameter import parameter_value_to_python

    value = None
    try:
        value = parameter_value_to_python(parameter_value)
    except RuntimeError as e:
        print(f'Runtime error {e} raised')
    return value


def get_parameter_type_string(parameter_type: int) -> str:
    """Name ros2cli prints for a ``ParameterType`` constant."""
    from rcl_interfaces.msg import ParameterType

    mapping = {
        ParameterType.PARAMETER_BOOL: 'boolean',
        ParameterType.PARAMETER_INTEGER: 'integer',
        ParameterType.PARAMETER_DOUBLE: 'double',
        ParameterType.PARAMETER_STRING: 'string',
        ParameterType.PARAMETER_BYTE_ARRAY: 'byte array',
        ParameterType.PARAMETER_BOOL_ARRAY: 'boolean array',
        ParameterType.PARAMETER_INTEGER_ARRAY: 'integer array',
        ParameterType.PARAMETER_DOUBLE_ARRAY: 'double array',
        ParameterType.PARAMETER_STRING_ARRAY: 'string array',
        ParameterType.PARAMETER_NOT_SET: 'not set',
    }
    return mapping[parameter_type]


def _client(direct: DirectNode, node_name: str):
    """Return the command's one ``AsyncParameterClient`` for ``node_name`` (made once)."""
    from rclpy.parameter_client import AsyncParameterClient

    clients = direct.cache.setdefault('parameter_clients', {})
    if node_name not in clients:
        clients[node_name] = AsyncParameterClient(direct.node, node_name)
    return clients[node_name]


def _ready_client(direct: DirectNode, node_name: str):
    """``AsyncParameterClient`` for ``node_name`` once its services answer (5 s at most)."""
    client = _client(direct, node_name)
    if not direct.spin_until(client.services_are_ready, SERVICE_WAIT_TIMEOUT):
        raise RuntimeError('Could not reach parameter services')
    return client


def _result(direct: DirectNode, node_name: str, call):
    """Response of ``call()`` (which sends one request and returns its future).

    A request is sent again after ``SERVICE_RESEND`` without an answer, at most until
    ``SERVICE_CALL_TIMEOUT``: a server that has not matched this client's response reader yet
    drops the response (seen after killed peers slowed DDS discovery), and ros2cli then waits
    forever. The parameter requests are idempotent, so a second copy changes nothing.
    """
    futures = [call()]
    deadline = time.monotonic() + SERVICE_CALL_TIMEOUT
    while not any(f.done() for f in futures):
        if time.monotonic() >= deadline:
            raise RuntimeError(f'No answer from the parameter services of node {node_name} '
                               f'within {SERVICE_CALL_TIMEOUT:g} s')
        direct.spin_until_future_complete(futures[-1], timeout_sec=SERVICE_RESEND)
        if not any(f.done() for f in futures) and time.monotonic() < deadline:
            futures.append(call())
    future = next(f for f in futures if f.done())
    response = future.result()
    if response is None:
        raise RuntimeError(
            f'Exception while calling service of node {node_name}: {future.exception()}')
    return response


def call_describe_parameters(*, node: DirectNode, node_name: str, parameter_names=None):
    """``DescribeParameters`` response of ``node_name``."""
    client = _ready_client(node, node_name)
    return _result(node, node_name, lambda: client.describe_parameters(parameter_names))


def call_get_parameters(*, node: DirectNode, node_name: str, parameter_names):
    """``GetParameters`` response of ``node_name``."""
    client = _ready_client(node, node_name)
    return _result(node, node_name, lambda: client.get_parameters(parameter_names))


def call_set_parameters(*, node: DirectNode, node_name: str, parameters):
    """``SetParameters`` response of ``node_name``."""
    client = _ready_client(node, node_name)
    return _result(node, node_name, lambda: client.set_parameters(parameters))


def call_list_parameters(*, node: DirectNode, node_name: str, prefixes=None):
    """Parameter names of ``node_name`` (``ListParameters``)."""
    client = _ready_client(node, node_name)
    return _result(node, node_name,
                   lambda: client.list_parameters(prefixes=prefixes)).result.names


def load_parameter_file(*, node: DirectNode, node_name: str, parameter_file: str,
                        use_wildcard: bool) -> None:
    """Set the parameters of a YAML parameter file on ``node_name``; print one line each."""
    from rclpy.parameter import parameter_dict_from_yaml_file

    client = _ready_client(node, node_name)
    parameters = list(parameter_dict_from_yaml_file(parameter_file, use_wildcard).values())
    response = _result(node, node_name,
                       lambda: client.load_parameter_file(parameter_file, use_wildcard))
    assert len(response.results) == len(parameters), 'Not all parameters set'
    for parameter, result in zip(parameters, response.results, strict=True):
        if result.successful:
            msg = f'Set parameter {parameter.name} successful'
            if result.reason:
                msg += ': ' + result.reason
            print(msg)
        else:
            msg = f'Set parameter {parameter.name} failed'
            if result.reason:
                msg += ': ' + result.reason
            print(msg, file=sys.stderr)


# --------------------------------------------------------------------------- helpers


def _add_node_argument(parser: argparse.ArgumentParser, *, optional: bool = False) -> None:
    if optional:
        parser.add_argument('node_name', nargs='?', help='Name of the ROS node')
    else:
        parser.add_argument('node_name', help='Name of the ROS node')


def _add_hidden_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        '--include-hidden-nodes', action='store_true',
        help='Consider hidden nodes as well')


def _add_timeout_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        '--timeout', metavar='N', type=int, default=1,
        help='Wait for N seconds until node becomes available (default %(default)s sec)')


def _find_node(args: argparse.Namespace) -> tuple[DirectNode, str | None]:
    """Open the direct node and wait for ``args.node_name``; ``None`` name if not found.

    The node counts as found when its name or its parameter services are visible (the
    services are often seen first); the wait lasts ``max(--spin-time, --timeout)`` at most.
    """
    node_name = get_absolute_node_name(args.node_name)
    direct = DirectNode(args, spin=False)
    _client(direct, node_name)  # made before the wait: matched by the server when it ends
    hidden = parse_node_name(node_name).name.startswith('_') and not args.include_hidden_nodes

    def found() -> bool:  # reads direct.node and its client anew: the wait may replace them
        return (node_is_visible(direct.node, node_name, args.include_hidden_nodes)
                or (not hidden and _client(direct, node_name).services_are_ready()))

    if not direct.spin_until(found, max(direct.wait_time, float(args.timeout)), restart=True):
        return direct, None
    return direct, node_name


# --------------------------------------------------------------------------- verbs


def _list_main(args: argparse.Namespace):
    node_name = get_absolute_node_name(args.node_name)
    with DirectNode(args, target_node=node_name) as direct:
        own_name = direct.node.get_fully_qualified_name()
        node_names = [
            n for n in get_node_names(
                node=direct.node, include_hidden_nodes=args.include_hidden_nodes)
            if n.full_name != own_name
        ]
        if node_name:
            if node_name not in [n.full_name for n in node_names]:
                return 'Node not found'
            node_names = [n for n in node_names if node_name == n.full_name]

        regex_filter = args.filter
        if regex_filter is not None:
            regex_filter = re.compile(regex_filter[0])

        responses = {}
        for name in node_names:
            responses[name] = call_list_parameters(
                node=direct, node_name=name.full_name, prefixes=args.param_prefixes)
        for name in sorted(responses.keys()):
            sorted_names = sorted(responses[name])
            if regex_filter is not None:
                sorted_names = [n for n in sorted_names if regex_filter.match(n)]
            if not args.node_name and sorted_names:
                print(f'{name.full_name}:')
            name_to_type_map = {}
            if args.param_type is True:
                resp = call_describe_parameters(
                    node=direct, node_name=name.full_name, parameter_names=sorted_names)
                for descriptor in resp.descriptors:
                    name_to_type_map[descriptor.name] = get_parameter_type_string(
                        descriptor.type)
            for parameter_name in sorted_names:
                if args.param_type is True:
                    print(f'  {parameter_name} (type: {name_to_type_map[parameter_name]})')
                else:
                    print(f'  {parameter_name}')
    return None


def _get_main(args: argparse.Namespace):
    from rcl_interfaces.msg import ParameterType

    direct, node_name = _find_node(args)
    with direct:
        if node_name is None:
            return 'Node not found'
        response = call_get_parameters(
            node=direct, node_name=node_name, parameter_names=[args.parameter_name])
        assert len(response.values) <= 1

        # requested parameter not set
        if not response.values:
            return 'Parameter not set'

        # extract type specific value
        pvalue = response.values[0]
        if pvalue.type == ParameterType.PARAMETER_BOOL:
            label, value = 'Boolean value is:', pvalue.bool_value
        elif pvalue.type == ParameterType.PARAMETER_INTEGER:
            label, value = 'Integer value is:', pvalue.integer_value
        elif pvalue.type == ParameterType.PARAMETER_DOUBLE:
            label, value = 'Double value is:', pvalue.double_value
        elif pvalue.type == ParameterType.PARAMETER_STRING:
            label, value = 'String value is:', pvalue.string_value
        elif pvalue.type == ParameterType.PARAMETER_BYTE_ARRAY:
            label, value = 'Byte values are:', list(pvalue.byte_array_value)
        elif pvalue.type == ParameterType.PARAMETER_BOOL_ARRAY:
            label, value = 'Boolean values are:', list(pvalue.bool_array_value)
        elif pvalue.type == ParameterType.PARAMETER_INTEGER_ARRAY:
            label, value = 'Integer values are:', list(pvalue.integer_array_value)
        elif pvalue.type == ParameterType.PARAMETER_DOUBLE_ARRAY:
            label, value = 'Double values are:', list(pvalue.double_array_value)
        elif pvalue.type == ParameterType.PARAMETER_STRING_ARRAY:
            label, value = 'String values are:', list(pvalue.string_array_value)
        elif pvalue.type == ParameterType.PARAMETER_NOT_SET:
            label, value = 'Parameter not set.', None
        else:
            return f"Unknown parameter type '{pvalue.type}'"

        # output response
        if not args.hide_type:
            if value is not None:
                print(label, value)
            else:
                print(label)
        else:
            print(value)
    return None


def _set_main(args: argparse.Namespace):
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    direct, node_name = _find_node(args)
    with direct:
        if node_name is None:
            return 'Node not found'
        parameter = Parameter()
        parameter.name = args.parameter_name
        parameter.value = get_parameter_value(string_value=args.value)
        response = call_set_parameters(node=direct, node_name=node_name, parameters=[parameter])

        # output response
        assert len(response.results) == 1
        result = response.results[0]
        if result.successful:
            msg = 'Set parameter successful'
            if result.reason:
                msg += ': ' + result.reason
            print(msg)
        else:
            msg = 'Setting parameter failed'
            if result.reason:
                msg += ': ' + result.reason
            print(msg, file=sys.stderr)
    return None


def _print_descriptor(descriptor) -> None:
    print('Parameter name:', descriptor.name)
    print('  Type:', get_parameter_type_string(descriptor.type))
    if descriptor.description:
        print('  Description:', descriptor.description)
    print('  Constraints:')
    if descriptor.read_only:
        print('    Read only: true')
    ranges = list(descriptor.floating_point_range) + list(descriptor.integer_range)
    if ranges:
        range_ = ranges[0]
        print('    Min value:', range_.from_value)
        print('    Max value:', range_.to_value)
        if range_.step:
            print('    Step:', range_.step)
    if descriptor.additional_constraints:
        print('    Additional constraints:', descriptor.additional_constraints)


def _describe_main(args: argparse.Namespace):
    direct, node_name = _find_node(args)
    with direct:
        if node_name is None:
            return 'Node not found'
        response = call_describe_parameters(
            node=direct, node_name=node_name, parameter_names=args.parameter_names or None)
        for descriptor in response.descriptors:
            _print_descriptor(descriptor)
    return None


def _insert_dict(dictionary: dict, key: str, value) -> None:
    split = key.split(PARAMETER_SEPARATOR_STRING, 1)
    if len(split) > 1:
        if split[0] not in dictionary:
            dictionary[split[0]] = {}
        _insert_dict(dictionary[split[0]], split[1], value)
    else:
        dictionary[key] = value


def _dump_main(args: argparse.Namespace):
    direct, absolute_node_name = _find_node(args)
    with direct:
        if absolute_node_name is None:
            return 'Node not found'
        node_name = parse_node_name(absolute_node_name)
        yaml_output = {node_name.full_name: {'ros__parameters': {}}}

        parameter_names = sorted(
            call_list_parameters(node=direct, node_name=absolute_node_name))
        response = call_get_parameters(
            node=direct, node_name=absolute_node_name, parameter_names=parameter_names)
        parameter_values = [get_value(parameter_value=v) for v in response.values]
        for param_name, pval in zip(parameter_names, parameter_values, strict=True):
            _insert_dict(yaml_output[node_name.full_name]['ros__parameters'], param_name, pval)
        print(yaml.dump(yaml_output, default_flow_style=False))
    return None


def _load_main(args: argparse.Namespace):
    direct, node_name = _find_node(args)
    with direct:
        if node_name is None:
            return 'Node not found'
        load_parameter_file(
            node=direct, node_name=node_name, parameter_file=args.parameter_file,
            use_wildcard=not args.no_use_wildcard)
    return None


# --------------------------------------------------------------------------- parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``list``/``get``/``set``/``describe``/``dump``/``load`` verbs to ``parser``."""
    verbs = parser.add_subparsers(
        title='Commands', metavar='Call `ros2 param <command> -h` for more detailed usage.')

    p = verbs.add_parser('list', help='Output a list of available parameters',
                         description='Output a list of available parameters.')
    add_node_arguments(p)
    _add_node_argument(p, optional=True)
    p.add_argument(
        '--filter', nargs=1,
        help='Only parameters matching the regex expression will be showed. '
             'Supports `re` regex syntax.')
    _add_hidden_argument(p)
    p.add_argument(
        '--param-prefixes', nargs='+', default=[],
        help='Only list parameters with the provided prefixes')
    p.add_argument(
        '--param-type', action='store_true',
        help='Print parameter types with parameter names')
    p.set_defaults(_main=_list_main)

    p = verbs.add_parser('get', help='Get parameter', description='Get parameter.')
    add_node_arguments(p)
    _add_node_argument(p)
    _add_hidden_argument(p)
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('--hide-type', action='store_true', help='Hide the type information')
    _add_timeout_argument(p)
    p.set_defaults(_main=_get_main)

    p = verbs.add_parser('set', help='Set parameter', description='Set parameter.')
    add_node_arguments(p)
    _add_node_argument(p)
    _add_hidden_argument(p)
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('value', help='Value of the parameter')
    _add_timeout_argument(p)
    p.set_defaults(_main=_set_main)

    p = verbs.add_parser(
        'describe', help='Show descriptive information about declared parameters',
        description='Show descriptive information about declared parameters.')
    add_node_arguments(p)
    _add_node_argument(p)
    _add_hidden_argument(p)
    p.add_argument('parameter_names', nargs='+', help='Names of the parameters')
    _add_timeout_argument(p)
    p.set_defaults(_main=_describe_main)

    p = verbs.add_parser(
        'dump', help='Show all of the parameters of a node in a YAML file format',
        description='Show all of the parameters of a node in a YAML file format.')
    add_node_arguments(p)
    _add_node_argument(p)
    _add_hidden_argument(p)
    _add_timeout_argument(p)
    p.set_defaults(_main=_dump_main)

    p = verbs.add_parser('load', help='Load parameter file for a node',
                         description='Load parameter file for a node.')
    add_node_arguments(p)
    _add_node_argument(p)
    _add_hidden_argument(p)
    p.add_argument('parameter_file', help='Parameter file')
    p.add_argument(
        '--no-use-wildcard', action='store_true',
        help="Do not load parameters in the '/**' namespace into the node")
    _add_timeout_argument(p)
    p.set_defaults(_main=_load_main)
