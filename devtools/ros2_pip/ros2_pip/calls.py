"""A node's parameter and lifecycle services, called from a view: reads may repeat, changes never.

An answer can be lost: rmw_fastrtps drops a response when the server has not matched the
client's response reader within 100 ms of answering, which happened under load and after
SIGKILLed peers had slowed discovery; the caller then waits in vain (ros2cli: forever). So:

- a request that only reads (GetParameters, ListParameters, DescribeParameters, GetState,
  GetAvailableTransitions) is sent again :data:`RESEND` after it went out unanswered, until
  :data:`ANSWER_TIMEOUT`;
- a change (SetParameters with values, ChangeState) is sent exactly once: a copy could apply
  it a second time (``ros2 param set`` made four ParameterEvents that way). SetParameters
  goes out only after an *empty* SetParameters request, which changes nothing and is
  repeated like a read, has been answered: from then on that service's answers reach this
  client. ChangeState has no request that changes nothing; it goes out once and unchecked.

Every function takes the view and plain arguments and returns plain data (lists, dicts,
numbers, strings), so that the daemon can send the answer as JSON.
"""

from __future__ import annotations

import time

from ros2_pip.errors import GraphError

__all__ = [
    'ANSWER_TIMEOUT',
    'RESEND',
    'SERVICE_TIMEOUT',
    'CALLS',
]

SERVICE_TIMEOUT = 5.0  # [s] for a node's service to match this view's client
RESEND = 1.0  # [s] a reading request unanswered this long goes out again
ANSWER_TIMEOUT = 10.0  # [s] after the first request: no answer, give up

CALLS: dict = {}


def _call(function):
    CALLS[function.__name__] = function
    return function


# --------------------------------------------------------------------------- the two ways


def _client(view, node: str, service: str, srv_type, unreachable: str):
    """Return the view's one client of ``<node>/<service>``, once it has matched the server."""
    with view.lock:
        client = view.cache.get((node, service))
        if client is None:
            client = view.node.create_client(srv_type, f'{node}/{service}')
            view.cache[(node, service)] = client
    if not view.wait(client.service_is_ready, SERVICE_TIMEOUT):
        raise GraphError(unreachable)
    return client


def _answer(future):
    error = future.exception()
    if error is not None:
        raise GraphError(str(error))
    return future.result()


def _forget(client, futures) -> None:
    for future in futures:
        if not future.done():
            client.remove_pending_request(future)


def read(view, client, request, no_answer: str):
    """Return the answer to ``request``, sent again every :data:`RESEND` s without one."""
    futures = []
    deadline = time.monotonic() + ANSWER_TIMEOUT
    while True:
        futures.append(client.call_async(request))
        wait = min(RESEND, deadline - time.monotonic())
        if view.wait(lambda: any(f.done() for f in futures), wait):
            break
        if time.monotonic() >= deadline:
            _forget(client, futures)
            raise GraphError(no_answer)
    done = next(f for f in futures if f.done())
    _forget(client, futures)
    return _answer(done)


def change(view, client, request, no_answer: str):
    """Return the answer to ``request``, sent once."""
    future = client.call_async(request)
    if not view.wait(future.done, ANSWER_TIMEOUT):
        _forget(client, [future])
        raise GraphError(no_answer)
    return _answer(future)


# --------------------------------------------------------------------------- parameters

# ParameterValue.type -> the field holding the value (rcl_interfaces/msg/ParameterType)
VALUE_FIELDS = {
    1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
    5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
    8: 'double_array_value', 9: 'string_array_value',
}


def _parameter_client(view, node: str, service: str):
    import rcl_interfaces.srv

    srv_type = getattr(rcl_interfaces.srv, ''.join(w.title() for w in service.split('_')))
    return _client(view, node, service, srv_type,
                   f'Could not reach the parameter services of node {node}')


def _no_answer(node: str) -> str:
    return f'No answer from the parameter services of node {node} within {ANSWER_TIMEOUT:g} s'


def tagged(value) -> dict:
    """Return a ParameterValue as ``{'type': <ParameterType>, 'value': <plain value>}``.

    Byte arrays travel as lists of ints (JSON has no bytes); an unset value is None.
    """
    field = VALUE_FIELDS.get(value.type)
    if field is None:
        return {'type': value.type, 'value': None}
    plain = getattr(value, field)
    if value.type == 5:
        plain = [ord(b) for b in plain]
    elif value.type > 5:
        plain = list(plain)
    return {'type': value.type, 'value': plain}


@_call
def param_list(view, node: str, prefixes=()) -> list[str]:
    """Return the names of ``node``'s parameters (under ``prefixes`` if given)."""
    from rcl_interfaces.srv import ListParameters

    client = _parameter_client(view, node, 'list_parameters')
    request = ListParameters.Request(prefixes=list(prefixes), depth=0)  # 0: every depth
    return list(read(view, client, request, _no_answer(node)).result.names)


@_call
def param_get(view, node: str, names) -> list[dict]:
    """Return the values of ``names`` (:func:`tagged`); empty if ``node`` has none."""
    from rcl_interfaces.srv import GetParameters

    client = _parameter_client(view, node, 'get_parameters')
    response = read(view, client, GetParameters.Request(names=list(names)), _no_answer(node))
    return [tagged(v) for v in response.values]


@_call
def param_describe(view, node: str, names) -> list[dict]:
    """Return the descriptors of ``names``: type, description, ranges, constraints."""
    from rcl_interfaces.srv import DescribeParameters

    client = _parameter_client(view, node, 'describe_parameters')
    response = read(view, client, DescribeParameters.Request(names=list(names)),
                    _no_answer(node))
    return [{
        'name': d.name, 'type': d.type, 'description': d.description,
        'read_only': d.read_only, 'additional_constraints': d.additional_constraints,
        'ranges': [[r.from_value, r.to_value, r.step]
                   for r in (*d.floating_point_range, *d.integer_range)],
    } for d in response.descriptors]


def _set(view, node: str, parameters) -> list[list]:
    """SetParameters with ``parameters``, sent once after the empty check; [ok, reason] each."""
    from rcl_interfaces.srv import SetParameters

    client = _parameter_client(view, node, 'set_parameters')
    read(view, client, SetParameters.Request(parameters=[]), _no_answer(node))
    response = change(view, client, SetParameters.Request(parameters=parameters),
                      _no_answer(node) + '; the change may have been applied')
    return [[r.successful, r.reason] for r in response.results]


@_call
def param_set(view, node: str, name: str, value: str) -> list:
    """Set one parameter from its command-line text (typed as YAML); [ok, reason]."""
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    parameter = Parameter(name=name, value=get_parameter_value(string_value=value))
    return _set(view, node, [parameter])[0]


def file_sections(path: str, node: str, use_wildcard: bool) -> list[str]:
    """Return the sections of a parameter file meant for ``node``: ``/**``, then its own.

    A section is keyed by the node's full name or by the name without its leading ``/``.
    """
    import yaml

    try:
        with open(path, encoding='utf-8') as f:
            content = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as error:
        raise GraphError(f'Could not read parameter file {path}: {error}') from None
    if not isinstance(content, dict):
        raise GraphError(f'{path} is not a ROS parameter file (no node sections)')
    keys = (['/**'] if use_wildcard else []) + [node, node.lstrip('/')]
    sections = [k for k in keys if k in content]
    if not sections:
        raise GraphError(f'{path} has no parameters for {node} (its sections: '
                         f'{", ".join(map(str, content))})')
    return sections


@_call
def param_load(view, node: str, path: str, use_wildcard: bool) -> list[list]:
    """Set the parameters a file holds for ``node`` in one request; [name, ok, reason] each."""
    from rclpy.parameter import parameter_dict_from_yaml_file

    parameters = {}
    for section in file_sections(path, node, use_wildcard):
        try:
            parameters.update(parameter_dict_from_yaml_file(path, target_nodes=[section]))
        except RuntimeError as error:
            raise GraphError(f'{path}: {error}') from None
    results = _set(view, node, list(parameters.values()))
    return [[name, ok, reason] for name, (ok, reason) in zip(parameters, results, strict=True)]


# --------------------------------------------------------------------------- lifecycle


def _lifecycle_client(view, node: str, service: str):
    import lifecycle_msgs.srv

    srv_type = {'get_state': lifecycle_msgs.srv.GetState,
                'get_available_transitions': lifecycle_msgs.srv.GetAvailableTransitions,
                'get_transition_graph': lifecycle_msgs.srv.GetAvailableTransitions,
                'change_state': lifecycle_msgs.srv.ChangeState}[service]
    return _client(view, node, service, srv_type, f'Could not reach service {node}/{service}')


def _lifecycle_no_answer(node: str, service: str) -> str:
    return f'No answer from service {node}/{service} within {ANSWER_TIMEOUT:g} s'


@_call
def lifecycle_state(view, node: str) -> list:
    """Return the node's current state: [label, id]."""
    from lifecycle_msgs.srv import GetState

    client = _lifecycle_client(view, node, 'get_state')
    state = read(view, client, GetState.Request(),
                 _lifecycle_no_answer(node, 'get_state')).current_state
    return [state.label, state.id]


@_call
def lifecycle_transitions(view, node: str, every: bool = False) -> list[list]:
    """Transitions available now (``every``: the whole graph): [label, id, start, goal]."""
    from lifecycle_msgs.srv import GetAvailableTransitions

    service = 'get_transition_graph' if every else 'get_available_transitions'
    client = _lifecycle_client(view, node, service)
    response = read(view, client, GetAvailableTransitions.Request(),
                    _lifecycle_no_answer(node, service))
    return [[t.transition.label, t.transition.id, t.start_state.label, t.goal_state.label]
            for t in response.available_transitions]


@_call
def lifecycle_change(view, node: str, label: str, transition_id: int) -> bool:
    """Ask for one transition, once; whether the node made it."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    client = _lifecycle_client(view, node, 'change_state')
    request = ChangeState.Request(transition=Transition(id=transition_id, label=label))
    return bool(change(view, client, request,
                       _lifecycle_no_answer(node, 'change_state')).success)
