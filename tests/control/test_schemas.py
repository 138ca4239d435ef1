"""The node schemas agree with the core rules they are derived from and state them exactly.

A schema entry that feeds a core field may only narrow that field's rule; the descriptor a node
declares says the same bound as the check it applies (an open bound is never shown as a closed
range); every default is valid for the node and for the core object it builds.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.reference import ReferenceProfile
from mrfob_control.core.validation import Bounds
from mrfob_control.schema import _field, build
from mrfob_control.schemas import CONTROLLER, REFERENCE, controller_schema
from mrfob_sim.schemas import ACTUATOR, ENVIRONMENT

SCHEMAS = (ACTUATOR, ENVIRONMENT, CONTROLLER, REFERENCE)
CORE = {'controller': (CONTROLLER, ControllerParams), 'reference': (REFERENCE, ReferenceProfile)}


def _feeding(schema_name):
    schema, cls = CORE[schema_name]
    return [(schema, cls, p) for p in schema.feeding()]


def _probe_values(b: Bounds):
    """Values at and just beyond each bound of a core rule."""
    for edge in (b.lower, b.upper):
        if edge is None:
            continue
        yield from (edge, math.nextafter(edge, -math.inf), math.nextafter(edge, math.inf))
    yield math.nan
    yield math.inf


@pytest.mark.parametrize(('schema', 'cls', 'spec'),
                         [x for name in CORE for x in _feeding(name)],
                         ids=lambda x: getattr(x, 'name', ''))
def test_a_value_the_node_accepts_the_core_accepts(schema, cls, spec):
    """At every edge of the core field's rule: schema accepts => the core object builds.

    Choices are the core's own.
    """
    defaults = {p.name: p.default for p in schema.feeding()}
    meta = _field(cls, spec.feeds).metadata
    if 'choices' in meta:
        assert spec.choices == meta['choices']
        return
    for v in _probe_values(meta['bounds']):
        if spec.check(v) is not None:
            continue
        build(cls, schema, {**defaults, spec.name: v})  # raises if the core refuses


@pytest.mark.parametrize('schema', SCHEMAS, ids=lambda s: s.node)
def test_defaults_satisfy_their_own_rules(schema):
    """Every declared default passes the rule declared with it."""
    for p in schema:
        if p.default is not None:
            assert p.check(p.default) is None, (p.name, p.default)


@pytest.mark.parametrize('name', sorted(CORE))
def test_defaults_build_the_core_object_with_the_core_defaults(name):
    """The node's defaults build the core object; where not narrowed they are the core's own."""
    schema, cls = CORE[name]
    built = build(cls, schema, {p.name: p.default for p in schema.feeding()})
    core = cls()
    for p in schema.feeding():
        head, _, rest = p.feeds.partition('.')
        got = getattr(getattr(built, head), rest) if rest else getattr(built, head)
        want = getattr(getattr(core, head), rest) if rest else getattr(core, head)
        if p.name == 'tau_max':  # the node always clamps (50 N m); the core has no limit
            assert (got, want) == (50.0, math.inf)
        else:
            assert got == want, p.name


def test_open_bounds_are_stated_as_rules_not_closed_ranges():
    """J_r > 0 is described as '0 < J_r <= 1e+06', P >= 0 as the range [0, 1e4]."""
    from mrfob_control.ros.parameters import descriptor

    j_r = descriptor(CONTROLLER['J_r'])
    assert list(j_r.floating_point_range) == []
    assert j_r.additional_constraints == '0 < J_r <= 1e+06; an integer is taken as this double'
    assert CONTROLLER['J_r'].check(0.0) == 'J_r = 0.0 must be > 0'
    assert CONTROLLER['J_r'].check(1e-300) is None
    p = descriptor(CONTROLLER['P'])
    assert [(r.from_value, r.to_value) for r in p.floating_point_range] == [(0.0, 1e4)]
    assert CONTROLLER['P'].check(0.0) is None and CONTROLLER['P'].check(-1e-300) is not None
    for schema in SCHEMAS:
        for spec in schema:
            d = descriptor(spec)
            if list(d.floating_point_range):
                assert spec.bounds.closed and not spec.bounds.allow_inf, spec.name


def test_narrowing_never_widens():
    """A schema's le/ge narrowing keeps the core's open lower bound (J_r) and drops inf."""
    assert CONTROLLER['J_r'].bounds == Bounds(lower=0.0, upper=1e6, lower_open=True)
    assert CONTROLLER['tau_max'].check(math.inf) is not None  # core: inf = no limit
    assert dataclasses.replace(CONTROLLER['tau_max'].bounds, allow_inf=True).check(
        'tau_max', math.inf) == math.inf


def test_with_defaults_replaces_only_the_named_defaults_and_checks_them():
    base = controller_schema(['joint1'])
    changed = base.with_defaults({'trigger': 'state'})
    assert changed['trigger'].default == 'state' and base['trigger'].default == 'timer'
    assert [p for p in changed if p.name != 'trigger'] == [p for p in base if p.name != 'trigger']
    with pytest.raises(ValueError, match="trigger 'sometimes' is not one of timer, state"):
        base.with_defaults({'trigger': 'sometimes'})
    with pytest.raises(KeyError):
        base.with_defaults({'no_such_parameter': 1})
