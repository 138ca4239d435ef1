"""A setting whose sampled loop diverges is refused: live, at start-up, in either timing.

The bound is the one core.passivity.stability derives (tests/control/test_loop_stability.py);
here the node must apply it: at 2 kHz omega_q above ~3636 rad/s (J_r = 0.154 kg m^2) is
refused, even with allow_non_passive; in real time a set stable without delay but not with a
tick of delay (~3284 rad/s, the observer on the applied torque) or with ticks
gain_scale_interval apart (~909 rad/s) is accepted with a warning.
"""

from __future__ import annotations

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from mrfob_control.controller_node import ControllerNode


def _controller(ros, *overrides):
    params = [Parameter('rate_hz', value=2000.0), *overrides]
    return ros.add(ControllerNode(context=ros.context, parameter_overrides=params))


def _set(node, **values):
    return node.set_parameters_atomically([Parameter(n, value=v) for n, v in values.items()])


def test_omega_q_1e6_is_refused_naming_the_pole_and_the_bound(ros):
    """The issue's ros2 param set omega_q 1000000.0 at 2 kHz: refused, nothing changes."""
    node = _controller(ros)
    before = list(node.core.params)
    result = _set(node, omega_q=1e6)
    assert not result.successful
    assert result.reason == (
        'sampled loop unstable at 2000 Hz, no delay: pole at z = -549 (|z| = 549 > 1) with the '
        'spring end free (tau_e = 0); the loop needs J_r omega_q T < 2 J_m: 77 >= 0.28 kg m^2, '
        'i.e. omega_q < ~3636 rad/s at J_r = 0.154 kg m^2')
    assert list(node.core.params) == before and node.get_parameter('omega_q').value != 1e6
    assert not _set(node, omega_q=3640.0).successful  # just outside the bound (3637.04)
    assert _set(node, omega_q=3630.0).successful  # just inside
    # Not a passivity matter: allow_non_passive does not let it through.
    assert _set(node, allow_non_passive=True).successful
    assert not _set(node, omega_q=1e6).successful


def test_real_time_risks_warn_and_lockstep_has_none(ros):
    """Real time: a tick of delay and 2 ms ticks are risks named in the warning; lockstep: none."""
    node = _controller(ros)
    assert _set(node, omega_q=3400.0).successful
    warning = node._verdicts['joint1'].warning
    assert 'but not with one tick of delay: sampled loop unstable at 2000 Hz, one-tick delay, ' \
           'observer on the applied torque' in warning
    assert 'but not when ticks come 2 ms apart' in warning
    assert _set(node, omega_q=1000.0).successful
    warning = node._verdicts['joint1'].warning
    assert 'one tick of delay' not in warning and 'ticks come 2 ms apart' in warning
    assert _set(node, omega_q=125.66).successful
    assert node._verdicts['joint1'].warning == ''
    lockstep = _controller(ros, Parameter('timing', value='lockstep'))
    assert _set(lockstep, omega_q=3400.0).successful
    assert lockstep._verdicts['joint1'].warning == ''


def test_pd_gains_are_judged_with_the_loop(ros):
    """A derivative gain the 2 kHz loop cannot take is refused on the locked end."""
    node = _controller(ros)
    result = _set(node, D=20.0)
    assert not result.successful and 'environment locked' in result.reason
    assert _set(node, D=0.2).successful


def test_an_unstable_start_up_setting_stops_the_node(ros):
    """-p omega_q:=1e6 at 2 kHz: the node is not built; the error is one line with the pole."""
    # A name of its own: the earlier tests' participants (their nodes named 'controller') may
    # linger in this one's graph cache after they left (rmw_dds_common's ghost nodes).
    with pytest.raises(ValueError, match='pole at z = -549 ') as info:
        ControllerNode(context=ros.context, cli_args=['--ros-args', '-r', '__node:=unstable'],
                       parameter_overrides=[Parameter('rate_hz', value=2000.0),
                                            Parameter('omega_q', value=1e6)])
    assert '\n' not in str(info.value) and 'omega_q < ~3636 rad/s' in str(info.value)
    # Nothing of it stays in the graph (a composed process goes on with its other nodes).
    probe = ros.add(Node('unstable_probe', context=ros.context))
    assert ros.spin_until(lambda: 'unstable' not in probe.get_node_names()
                          and probe.count_publishers('/controller_state') == 0, 30.0), (
        probe.get_node_names_and_namespaces(), probe.count_publishers('/controller_state'))
    assert 'unstable_probe' in probe.get_node_names()
