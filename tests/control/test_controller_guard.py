"""The guard as the running controller applies it: refusals at any timing, risks in real time."""

from __future__ import annotations

import dataclasses

from mrfob_control.controller_guard import controller_verdict
from mrfob_control.core.compensation import ControllerParams
import pytest

J_M, K = 0.14, 58.0  # Table I


def _verdict(omega_q: float, timing: str, mode: str = 'mrfob'):
    params = dataclasses.replace(ControllerParams(), compensation=mode, J_r=0.2,
                                 omega_q=omega_q)
    return controller_verdict(J_M, K, params, period=5e-4, timing=timing, interface='mrfob',
                              gain_scale_interval=0.002)


@pytest.mark.parametrize('timing', ['lockstep', 'realtime'])
def test_an_unstable_sampled_loop_is_judged_so_at_either_timing(timing):
    assert _verdict(125.66, timing).stable
    # J_r omega_q T < 2 J_m: omega_q < 2800 rad/s at J_r = 0.2 kg m^2, 2 kHz
    assert _verdict(2750.0, timing).stable and not _verdict(2850.0, timing).stable
    assert 'omega_q < ~2800 rad/s' in _verdict(2850.0, timing).stability.reason


def test_the_real_time_risks_only_warn_and_only_in_real_time():
    """omega_q = 1000 rad/s: stable at 2 kHz, not with ticks 2 ms apart (a warning)."""
    realtime, lockstep = _verdict(1000.0, 'realtime'), _verdict(1000.0, 'lockstep')
    assert realtime.stable and realtime.passive and lockstep.stable
    assert 'ticks come 2 ms apart' in realtime.warning and lockstep.warning == ''
    assert _verdict(125.66, 'realtime').warning == ''


def test_no_mrfob_no_verdict():
    assert _verdict(1e6, 'realtime', mode='none') is None
