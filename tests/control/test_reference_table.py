"""The table reference profile: piecewise-linear through its points, validated field by field."""

from __future__ import annotations

import math

from mrfob_control.core.reference import evaluate, ReferenceProfile
import numpy as np
import pytest


def test_table_interpolates_linearly_and_holds_outside():
    """Between points the value is on the straight line; before / after it is the end value."""
    profile = ReferenceProfile(kind='table', offset=0.1, table_t=[0.5, 1.0, 3.0],
                               table_tau_ref=[0.0, 2.0, -2.0])
    t = np.array([0.0, 0.5, 0.75, 1.0, 2.0, 2.5, 3.0, 10.0])
    # 0.75 s: half-way from 0 to 2 over [0.5, 1]; 2.5 s: three quarters of the way 2 -> -2.
    want = 0.1 + np.array([0.0, 0.0, 1.0, 2.0, 0.0, -1.0, -2.0, -2.0])
    np.testing.assert_allclose(evaluate(profile, t), want, atol=1e-15)
    assert isinstance(evaluate(profile, 0.75), float)
    assert profile.table_t == (0.5, 1.0, 3.0)  # lists are stored as tuples of floats


@pytest.mark.parametrize(('fields', 'message'), [
    ({'kind': 'table'}, 'at least one point'),
    ({'kind': 'table', 'table_t': [0.0, 1.0], 'table_tau_ref': [1.0]}, 'table_tau_ref has 1'),
    ({'kind': 'table', 'table_t': [0.0, 1.0, 1.0], 'table_tau_ref': [0, 1, 2]},
     r'table_t\[2\]'),
    ({'kind': 'table', 'table_t': [-1.0, 1.0], 'table_tau_ref': [0, 1]}, r'table_t\[0\]'),
    ({'kind': 'table', 'table_t': [0.0, 1.0], 'table_tau_ref': [0, math.nan]},
     r'table_tau_ref\[1\]'),
    ({'kind': 'table', 'table_t': 'fast', 'table_tau_ref': [0]}, 'table_t must be a list'),
])
def test_invalid_tables_are_rejected_naming_the_field(fields, message):
    """Each invalid table raises ValueError whose text names the field and the entry."""
    with pytest.raises(ValueError, match=message):
        ReferenceProfile(**fields)


def test_table_round_trips_through_dict():
    """from_dict(to_dict(p)) == p for a table profile."""
    p = ReferenceProfile(kind='table', table_t=(0.0, 1.0), table_tau_ref=(0.0, 0.5))
    assert ReferenceProfile.from_dict(p.to_dict()) == p
