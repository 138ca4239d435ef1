"""The arm report's numbers, from an :class:`~mrfob_tools.arm.runner.ArmRun` (numpy only).

Per surface window (soft, stiff): end-effector force RMSE of F_d - F over the window and over
its sine; static force error, the mean over the window's steps of |F_d - mean F| over the
last 20 % of each step (:func:`mrfob_tools.metrics.steady_state_error`); overshoot, the mean
over the steps of F_d of at least 1 N (the run's first from contact at 0 N included) of
:func:`mrfob_tools.metrics.overshoot` [%]; the energy that went into the
surface during the window. Per joint: RMSE of tau_ref - tau_s over the whole run and over
the sines alone (friction's share, without the steps' transients), and the static torque
error (as the force's, on tau_ref - tau_s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrfob_tools import metrics as m
from mrfob_tools.arm.protocol import ArmProtocol
from mrfob_tools.arm.runner import ArmRun

__all__ = ['ArmMetrics', 'WindowMetrics', 'arm_metrics']

STEADY_FRACTION = 0.2  # static errors: mean over the last 20 % of each step
MIN_STEP = 1.0  # [N]: smaller changes of F_d (a window starting where the last ended) are no step


@dataclass(frozen=True)
class WindowMetrics:
    """Force metrics of one surface window."""

    surface: str
    rmse_F: float  # [N], the whole window
    rmse_F_sine: float  # [N], its sine part
    static_F: float  # [N], mean |static error| over the window's steps
    overshoot: float  # [%], mean over the window's steps
    E_env: float  # [J], energy into the surface during the window


@dataclass(frozen=True)
class ArmMetrics:
    """The report's numbers for one run."""

    label: str
    finite: bool  # the run stayed finite (stable enough to finish)
    windows: tuple[WindowMetrics, ...]
    rmse_tau: np.ndarray  # [N m] per joint, whole run
    rmse_tau_sine: np.ndarray  # [N m] per joint, over the sines (no step transients)
    static_tau: np.ndarray  # [N m] per joint, mean |static error| over every step
    E_env: float  # [J], whole run
    min_eps_frc: np.ndarray  # [J] per joint, min over t of E_frc - E_MR-FOB


def _overshoot(t, ref, y) -> np.ndarray:
    """Overshoot [%] of each step of the reference of at least MIN_STEP (the first from 0)."""
    out = []
    previous = 0.0 if t.size and t[0] == 0.0 else None
    for i0, i1 in m.step_segments(t, ref):
        level = ref[i0]
        if previous is not None and abs(level - previous) >= MIN_STEP:
            out.append(m.overshoot(t[i0:i1], ref[i0:i1], y[i0:i1])[0])
        previous = level
    return np.asarray(out)


def arm_metrics(protocol: ArmProtocol, run: ArmRun) -> ArmMetrics:
    """Return the metrics of ``run`` under ``protocol`` (NaN where the run did not get)."""
    windows = []
    static_tau = []
    sines = np.zeros(run.t.shape, dtype=bool)
    steps = {s: (a, b) for s, a, b in protocol.step_windows()}
    for surface, t0, t1 in protocol.windows():
        w = m.window(run.t, t0, t1)
        a, b = steps[surface]
        s = m.window(run.t, a, b)
        sine = w & ~s
        sines |= sine
        t, ref, y = run.t[s], run.f_d[s], run.F[s]
        sse = m.steady_state_error(t, ref, y, STEADY_FRACTION)
        ovs = _overshoot(t, ref, y)
        e_env = run.E_env[w]
        windows.append(WindowMetrics(
            surface, m.rmse(run.f_d[w], run.F[w]), m.rmse(run.f_d[sine], run.F[sine]),
            float(np.mean(np.abs(sse))), float(np.nanmean(ovs)),
            float(e_env[-1] - e_env[0]) if e_env.size else float('nan')))
        # Per joint static torque error on the steps: the reference tau_ref is not piecewise
        # constant (the hold and g(q) move it a little), so the segments come from F_d.
        err = run.tau_ref[s] - run.tau_s[s]
        per_step = []
        for i0, i1 in m.step_segments(t, ref):
            j0 = i1 - max(1, int(round(STEADY_FRACTION * (i1 - i0))))
            per_step.append(np.abs(np.mean(err[j0:i1], axis=0)))
        static_tau.append(np.mean(per_step, axis=0))
    e = run.tau_ref - run.tau_s
    return ArmMetrics(
        run.label, run.finite, tuple(windows), np.sqrt(np.mean(e * e, axis=0)),
        np.sqrt(np.mean(e[sines] ** 2, axis=0)),
        np.mean(static_tau, axis=0), float(run.E_env[-1] - run.E_env[0]),
        np.min(run.eps_frc, axis=0))
