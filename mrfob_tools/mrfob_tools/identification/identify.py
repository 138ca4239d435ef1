"""Identify J_m and the friction of an actuator from recorded runs: the whole procedure.

records (:mod:`.record`) -> filtered regression data (:mod:`.signals`) -> fit samples with
held-out folds (:mod:`.dataset`) -> every model fitted (:mod:`.static_models`, :mod:`.lugre`)
-> cross-validated choice (:mod:`.selection`). Before fitting, the data are checked for what
an identification needs, and an :class:`IdentificationError` names the first thing missing:
enough recorded time, a torque that did not saturate, motion in both directions, speeds over
at least a decade (for the Stribeck and LuGre models) and accelerations (for J_m).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from mrfob_tools.identification.dataset import build_dataset, Dataset
from mrfob_tools.identification.errors import IdentificationError
from mrfob_tools.identification.fit import FitResult
from mrfob_tools.identification.record import ActuatorRecord, load_record
from mrfob_tools.identification.selection import cross_validate, CrossValidation, \
    fit_models, MODELS
from mrfob_tools.identification.signals import DEFAULT_V_MIN, DEFAULT_WINDOW, prepare, Signals

__all__ = ['Identification', 'identify', 'identify_bags']

MIN_DURATION = 2.0  # shortest usable record [s]
MAX_EXCLUDED = 0.05  # largest share of saturated / timed-out samples [-]
MIN_MOVING_TIME = 1.0  # least time in motion per direction [s]
MIN_SPEED_DECADES = 1.0  # speed range the Stribeck and LuGre models need [decades]
MAX_REL_SE_J_M = 0.2  # J_m counts as identified when its standard error is below this share


@dataclass(frozen=True)
class Identification:
    """Everything the identification found: fits, held-out errors, the chosen model."""

    signals: tuple[Signals, ...]
    dataset: Dataset
    fits: dict[str, FitResult]
    cv: CrossValidation

    @property
    def chosen(self) -> FitResult:
        """The fit of the chosen model."""
        return self.fits[self.cv.chosen]

    @property
    def sources(self) -> tuple[str, ...]:
        """The records' origins (bag paths)."""
        return tuple(s.source for s in self.signals)


def _check_record(rec: ActuatorRecord) -> None:
    if rec.duration < MIN_DURATION:
        msg = (f'{rec.source}: {rec.duration:.3g} s of actuator states, too short (need at '
               f'least {MIN_DURATION:g} s)')
        raise IdentificationError(msg)
    share = float(np.mean(rec.excluded))
    if share > MAX_EXCLUDED:
        sat = float(np.mean(rec.saturated))
        what = (f'tau_m saturated on {100 * sat:.1f} % of the samples (tau_max too low for the '
                'excitation)') if sat >= 0.5 * share else (
            f'{100 * share:.1f} % of the samples ran without command or environment')
        msg = f'{rec.source}: {what}; at most {100 * MAX_EXCLUDED:g} % may be excluded'
        raise IdentificationError(msg)


def _check_motion(ds: Dataset, models: Sequence[str]) -> None:
    spacing = np.array([s.period * s.fit_step for s in ds.signals])[ds.record]  # [s]
    v_min = min(s.v_min for s in ds.signals)
    for name, sel in (('positive', ds.moving & (ds.v > 0)), ('negative', ds.moving & (ds.v < 0))):
        moving_time = float(np.sum(spacing[sel]))
        if moving_time < MIN_MOVING_TIME:
            msg = (f"not enough motion: {moving_time:.2g} s at {name} theta' faster than "
                   f'{v_min:.3g} rad/s (need {MIN_MOVING_TIME:g} s in each direction; run the '
                   'identification protocol)')
            raise IdentificationError(msg)
    if any(m in models for m in ('stribeck', 'lugre')):
        speeds = np.abs(ds.v[ds.moving])
        lo, hi = np.percentile(speeds, [2.0, 98.0])
        if math.log10(hi / lo) < MIN_SPEED_DECADES:
            msg = (f'speeds only from {lo:.3g} to {hi:.3g} rad/s: the Stribeck and LuGre models '
                   f'need at least {MIN_SPEED_DECADES:g} decade of speed (or choose --models '
                   'viscous coulomb_viscous)')
            raise IdentificationError(msg)


def identify(records: Sequence[ActuatorRecord], *, window: float = DEFAULT_WINDOW,
             v_min: float = DEFAULT_V_MIN, velocity: str = 'theta_dot',
             models: Sequence[str] = MODELS, n_folds: int = 5,
             log: Callable[[str], None] | None = None) -> Identification:
    """Identify J_m and the friction models from ``records`` (see the module docstring)."""
    say = log or (lambda _m: None)
    unknown = [m for m in models if m not in MODELS]
    if unknown or not models:
        msg = f'models {unknown or "none"}: choose from {", ".join(MODELS)}'
        raise IdentificationError(msg)
    models = tuple(m for m in MODELS if m in models)
    if not records:
        raise IdentificationError('no records to identify from')
    for rec in records:
        _check_record(rec)
    signals = tuple(prepare(r, window=window, v_min=v_min, velocity=velocity)
                    for r in records)
    ds = build_dataset(signals, n_folds=n_folds)
    _check_motion(ds, models)
    say(f'fitting {", ".join(models)} to {ds.size} samples')
    fits = fit_models(ds, np.ones(ds.size, dtype=bool), models=models)
    say(f'cross-validating over {n_folds} folds')
    cv = cross_validate(ds, fits)
    result = Identification(signals, ds, fits, cv)
    chosen = result.chosen
    if chosen.se('J_m') > MAX_REL_SE_J_M * abs(chosen['J_m']) or chosen['J_m'] <= 0.0:
        msg = (f'J_m not identified (J_m = {chosen["J_m"]:.3g} +- {chosen.se("J_m"):.2g} kg '
               'm^2): not enough acceleration in the data (reversals, speed steps)')
        raise IdentificationError(msg)
    return result


def identify_bags(paths: Sequence[Path | str], **kwargs) -> Identification:
    """Load the bags' actuator states and :func:`identify` (same keyword arguments)."""
    return identify([load_record(p) for p in paths], **kwargs)
