"""``ros2 param list|get|set|describe|dump|load``: a node's parameters, through its services.

The calls themselves (one SetParameters per change, reads that may repeat) are in
``ros2_pip.calls``; this module finds the node and prints the answers as ros2cli does.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

from ros2_pip.errors import NodeNotFoundError
from ros2_pip.graph import open_graph
from ros2_pip.names import absolute
from ros2_pip.options import GRAPH, HIDDEN_NODES, NODE, TIMEOUT, Verb, arg

__all__ = ['VERBS', 'TYPE_NAMES', 'python_value']

# rcl_interfaces/msg/ParameterType -> (word of `describe` and `list --param-type`, `get` label)
TYPE_NAMES = {
    0: ('not set', 'Parameter not set.'),
    1: ('boolean', 'Boolean value is:'),
    2: ('integer', 'Integer value is:'),
    3: ('double', 'Double value is:'),
    4: ('string', 'String value is:'),
    5: ('byte array', 'Byte values are:'),
    6: ('boolean array', 'Boolean values are:'),
    7: ('integer array', 'Integer values are:'),
    8: ('double array', 'Double values are:'),
    9: ('string array', 'String values are:'),
}


def python_value(tagged: dict):
    """Return the Python value of a parameter as ``ros2_pip.calls.tagged`` sends it."""
    if tagged['type'] == 5:
        return [bytes([b]) for b in tagged['value']]
    return tagged['value']


def _node(graph, args: argparse.Namespace, timeout: float) -> str:
    """Return the node's full name once it is in the graph; raise NodeNotFoundError if not."""
    node = absolute(args.node_name)
    if not graph.find_node(node, args, include_hidden=args.include_hidden_nodes,
                           timeout=timeout, service='get_parameters'):
        raise NodeNotFoundError
    return node


# --------------------------------------------------------------------------- verbs


def _list(args: argparse.Namespace) -> str | None:
    pattern = re.compile(args.filter[0]) if args.filter else None
    with open_graph(args) as graph:
        if args.node_name:
            targets = [_node(graph, args, timeout=0.0)]
        else:
            graph.discovered(args.spin_time)
            with_services = {name[:-len('/list_parameters')] for name, _ in
                             graph.call('services') if name.endswith('/list_parameters')}
            targets = sorted(set(graph.node_names(args.include_hidden_nodes)) & with_services)
        for node in targets:
            names = sorted(graph.call('param_list', node=node, prefixes=args.param_prefixes))
            if pattern is not None:
                names = [n for n in names if pattern.match(n)]
            if not args.node_name and names:
                print(f'{node}:')
            if args.param_type and names:
                kinds = {d['name']: TYPE_NAMES[d['type']][0] for d in
                         graph.call('param_describe', node=node, names=names)}
                for name in names:
                    print(f'  {name} (type: {kinds[name]})')
            else:
                for name in names:
                    print(f'  {name}')
    return None


def _get(args: argparse.Namespace) -> str | None:
    with open_graph(args) as graph:
        node = _node(graph, args, args.timeout)
        values = graph.call('param_get', node=node, names=[args.parameter_name])
    if not values:
        return 'Parameter not set'
    kind = values[0]['type']
    if kind not in TYPE_NAMES:
        return f"Unknown parameter type '{kind}'"
    value = python_value(values[0])
    if args.hide_type:
        print(value)
    elif value is None:
        print(TYPE_NAMES[kind][1])
    else:
        print(TYPE_NAMES[kind][1], value)
    return None


def _set(args: argparse.Namespace) -> str | None:
    with open_graph(args) as graph:
        node = _node(graph, args, args.timeout)
        ok, reason = graph.call('param_set', node=node, name=args.parameter_name,
                                value=args.value)
    # A refusal is reported but is not a failure of the command (exit 0), as in ros2cli:
    # scripts tell the two apart by the line.
    if ok:
        print('Set parameter successful' + (f': {reason}' if reason else ''))
    else:
        print('Setting parameter failed' + (f': {reason}' if reason else ''), file=sys.stderr)
    return None


def _describe(args: argparse.Namespace) -> str | None:
    with open_graph(args) as graph:
        node = _node(graph, args, args.timeout)
        descriptors = graph.call('param_describe', node=node, names=args.parameter_names)
    for d in descriptors:
        print(f'Parameter name: {d["name"]}')
        print(f'  Type: {TYPE_NAMES[d["type"]][0]}')
        if d['description']:
            print(f'  Description: {d["description"]}')
        print('  Constraints:')
        if d['read_only']:
            print('    Read only: true')
        if d['ranges']:
            low, high, step = d['ranges'][0]
            print(f'    Min value: {low}\n    Max value: {high}')
            if step:
                print(f'    Step: {step}')
        if d['additional_constraints']:
            print(f'    Additional constraints: {d["additional_constraints"]}')
    return None


def _nested(names: list[str], values: list) -> dict:
    """{'a.b': 1} as {'a': {'b': 1}}: the layout of a parameter file."""
    tree: dict = {}
    for name, value in zip(names, values, strict=True):
        *path, leaf = name.split('.')
        branch = tree
        for part in path:
            branch = branch.setdefault(part, {})
        branch[leaf] = value
    return tree


def _dump(args: argparse.Namespace) -> str | None:
    import yaml

    with open_graph(args) as graph:
        node = _node(graph, args, args.timeout)
        names = sorted(graph.call('param_list', node=node))
        values = [python_value(v) for v in graph.call('param_get', node=node, names=names)]
    tree = {node: {'ros__parameters': _nested(names, values)}}
    print(yaml.dump(tree, default_flow_style=False))
    return None


def _load(args: argparse.Namespace) -> str | None:
    with open_graph(args) as graph:
        node = _node(graph, args, args.timeout)
        results = graph.call('param_load', node=node, path=os.path.abspath(args.parameter_file),
                             use_wildcard=not args.no_use_wildcard)
    for name, ok, reason in results:
        line = f'Set parameter {name} ' + ('successful' if ok else 'failed')
        print(line + (f': {reason}' if reason else ''), file=sys.stdout if ok else sys.stderr)
    return None


NAME = arg('parameter_name', help='the parameter')

VERBS = (
    Verb('describe', 'Print the type, description and constraints of parameters', _describe, (
        *GRAPH, NODE, HIDDEN_NODES, TIMEOUT,
        arg('parameter_names', nargs='+', help='the parameters'),
    )),
    Verb('dump', 'Print all parameters of a node as a parameter file (YAML)', _dump, (
        *GRAPH, NODE, HIDDEN_NODES, TIMEOUT,
    )),
    Verb('get', 'Print the value of a parameter', _get, (
        *GRAPH, NODE, HIDDEN_NODES, NAME, TIMEOUT,
        arg('--hide-type', action='store_true', help='print the value alone'),
    )),
    Verb('list', 'Print the parameter names of a node, or of every node', _list, (
        *GRAPH,
        arg('node_name', nargs='?', help='the node (default: every node)'),
        HIDDEN_NODES,
        arg('--filter', nargs=1, metavar='REGEX',
            help='only the names this regular expression matches from their start'),
        arg('--param-prefixes', nargs='+', default=[], metavar='PREFIX',
            help='only the names under these prefixes'),
        arg('--param-type', action='store_true', help="print each parameter's type too"),
    )),
    Verb('load', 'Set the parameters a parameter file (YAML) holds for a node', _load, (
        *GRAPH, NODE, HIDDEN_NODES, TIMEOUT,
        arg('parameter_file', help='the file, as `ros2 param dump` writes it'),
        arg('--no-use-wildcard', action='store_true',
            help="leave out the file's /** section (meant for every node)"),
    )),
    Verb('set', 'Set a parameter (in one request: one change)', _set, (
        *GRAPH, NODE, HIDDEN_NODES, NAME,
        arg('value', help='the value, typed as YAML: 3 integer, 3.0 double, true, [1, 2], text'),
        TIMEOUT,
    )),
)
