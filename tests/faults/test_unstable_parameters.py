"""A setting whose sampled loop diverges is refused: live, at start-up, in either timing.

The bound is the one core.passivity.stability derives (tests/control/test_loop_stability.py);
here the node must apply it as it closes the loop: real time (rate 2 kHz, one tick of delay,
the observer on the applied torque) refuses omega_q above ~3284 rad/s at J_r = 0.154 kg m^2,
lockstep (no delay) above ~3636 rad/s; allow_non_passive does not override it.
"""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from mrfob_control.controller_node import ControllerNode


def _controller(ros, *overrides):
    params = [Parameter('rate_hz', value=2000.0), *overrides]
    return ros.add(ControllerNode(context=ros.context, parameter_overrides=params))


def _set(node, **values):
    return node.set_parameters_atomically([Parameter(n, value=v) for n, v in values.items()])


def test_realtime_refuses_omega_q_1e6_naming_the_pole_and_the_bound(ros):
    """The issue's ros2 param set omega_q 1000000.0 at 2 kHz: refused, nothing changes."""
    node = _controller(ros)
    before = list(node.core.params)
    result = _set(node, omega_q=1e6)
    assert not result.successful
    assert result.reason.startswith('sampled loop unstable at 2000 Hz, one-tick delay, observer '
                                    'on the applied torque: pole at z = ')
    assert 'omega_q < ~3284 rad/s at J_r = 0.154 kg m^2' in result.reason
    assert list(node.core.params) == before and node.get_parameter('omega_q').value != 1e6
    assert _set(node, omega_q=3280.0).successful  # just inside the bound (3284.46)
    # Accepted, but a starved loop (ticks gain_scale_interval = 2 ms apart, still at full
    # gains) would diverge: said in the warning (and /diagnostics).
    assert 'not when ticks come 2 ms apart' in node._verdicts['joint1'].warning
    assert _set(node, omega_q=125.66).successful
    assert node._verdicts['joint1'].warning == ''
    assert not _set(node, omega_q=3290.0).successful
    # Not a passivity matter: allow_non_passive does not let it through.
    assert _set(node, allow_non_passive=True).successful
    assert not _set(node, omega_q=1e6).successful


def test_lockstep_judges_the_loop_without_delay(ros):
    """Lockstep has no delay: 3600 rad/s is stable there (refused in real time), 3700 is not."""
    node = _controller(ros, Parameter('timing', value='lockstep'))
    assert _set(node, omega_q=3600.0).successful
    result = _set(node, omega_q=3700.0)
    assert not result.successful and 'at 2000 Hz, no delay' in result.reason
    assert 'J_r omega_q T < 2 J_m' in result.reason
    live = _controller(ros)
    assert not _set(live, omega_q=3600.0).successful


def test_pd_gains_are_judged_with_the_loop(ros):
    """A derivative gain the 2 kHz loop cannot take is refused on the locked end."""
    node = _controller(ros)
    result = _set(node, D=20.0)
    assert not result.successful and 'environment locked' in result.reason
    assert _set(node, D=0.2).successful


def test_an_unstable_start_up_setting_stops_the_node(ros):
    """-p omega_q:=1e6 at 2 kHz: the node is not built; the error is one line with the pole."""
    with pytest.raises(ValueError, match='pole at z = ') as info:
        ControllerNode(context=ros.context,
                       parameter_overrides=[Parameter('rate_hz', value=2000.0),
                                            Parameter('omega_q', value=1e6)])
    assert '\n' not in str(info.value) and 'omega_q < ~3284 rad/s' in str(info.value)
