"""Fitting every model and choosing one by its error on held-out stretches of the record.

A model with more parameters always fits its training data at least as well, so the choice is
made on data the fit has not seen: K-fold cross-validation over the blocks of
:mod:`.dataset`. Each model is refitted on K - 1 folds and predicts tau_m - tau_e on the
held-out fold; the error is the RMSE over the held-out *moving* samples (where every model,
static or dynamic, makes a prediction of the same quantity). The chosen model is the simplest
one whose mean held-out RMSE is within one standard error (over the folds) of the best
(the "one-standard-error rule"): extra parameters must buy more than the noise of the
comparison. Order of simplicity: viscous, Coulomb + viscous, Stribeck (eq. 21), LuGre (eq. 18).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from mrfob_tools.identification.dataset import Dataset
from mrfob_tools.identification.errors import IdentificationError
from mrfob_tools.identification.fit import FitResult
from mrfob_tools.identification.lugre import fit_lugre, predict_lugre
from mrfob_tools.identification.static_models import fit_static, predict_static, \
    STATIC_MODELS

__all__ = ['MODELS', 'CrossValidation', 'cross_validate', 'fit_models', 'predict']

MODELS = (*STATIC_MODELS, 'lugre')
MIN_SAMPLES = 50  # fewest training samples a fold may have
# A held-out refit of the LuGre model starts at the optimum on all data, a few steps away:
# its iterations are capped (each costs a finite-difference Jacobian of 8 simulations).
REFIT_ITERATIONS = 8


def predict(fit: FitResult, ds: Dataset, select: np.ndarray) -> np.ndarray:
    """Return the model's tau_m - tau_e [N m] at the dataset samples ``select``."""
    if fit.model == 'lugre':
        return predict_lugre(fit, ds, select)
    return predict_static(fit, ds.v[select], ds.a[select])


def fit_models(ds: Dataset, train: np.ndarray, start: dict[str, FitResult] | None = None,
               models: tuple[str, ...] = MODELS) -> dict[str, FitResult]:
    """Fit ``models`` on the samples ``train`` (static: its moving part).

    ``start`` (fits of the same models on more data) warm-starts v_s and sigma_0.
    """
    moving = train & ds.moving
    if np.count_nonzero(moving) < MIN_SAMPLES:
        msg = (f'{np.count_nonzero(moving)} moving samples to fit, need at least '
               f'{MIN_SAMPLES}: not enough motion')
        raise IdentificationError(msg)
    out: dict[str, FitResult] = {}
    for model in models:
        if model in STATIC_MODELS:
            v_s0 = start[model]['v_s'] if start and model == 'stribeck' else None
            out[model] = fit_static(model, ds.v[moving], ds.a[moving], ds.F[moving], v_s0=v_s0)
    if 'lugre' in models:
        base = out.get('stribeck') or fit_static('stribeck', ds.v[moving], ds.a[moving],
                                                 ds.F[moving])
        first = {n: base[n] for n in base.names}
        sigma_0, max_nfev = None, None
        if start and 'lugre' in start:
            first = {n: start['lugre'][n] for n in start['lugre'].names}
            sigma_0, max_nfev = start['lugre']['sigma_0'], REFIT_ITERATIONS
        out['lugre'] = fit_lugre(ds, train, first, sigma_0=sigma_0, max_nfev=max_nfev)
    return out


@dataclass(frozen=True)
class CrossValidation:
    """Held-out RMSE [N m] per model and fold, and the model chosen from them."""

    fold_rmse: dict[str, np.ndarray]  # on held-out moving samples
    fold_rmse_all: dict[str, np.ndarray]  # on all held-out valid samples (for the report)
    chosen: str

    def mean(self, model: str) -> float:
        """Mean held-out RMSE of ``model`` [N m]."""
        return float(np.mean(self.fold_rmse[model]))

    def se(self, model: str) -> float:
        """Return the standard error of that mean over the folds [N m]."""
        r = self.fold_rmse[model]
        return float(np.std(r, ddof=1) / math.sqrt(r.size)) if r.size > 1 else math.nan


def cross_validate(ds: Dataset, full: dict[str, FitResult]) -> CrossValidation:
    """Refit every model of ``full`` K times, each fold held out once; choose the model."""
    models = tuple(m for m in MODELS if m in full)
    moving: dict[str, list] = {m: [] for m in models}
    every: dict[str, list] = {m: [] for m in models}
    for k in range(ds.n_folds):
        test = ds.fold == k
        fits = fit_models(ds, ~test, start=full, models=models)
        for m in models:
            for sel, bucket in ((test & ds.moving, moving), (test, every)):
                if np.any(sel):
                    err = ds.F[sel] - predict(fits[m], ds, sel)
                    bucket[m].append(float(np.sqrt(np.mean(err**2))))
    cv = CrossValidation({m: np.asarray(moving[m]) for m in models},
                         {m: np.asarray(every[m]) for m in models}, chosen='')
    best = min(models, key=cv.mean)
    limit = cv.mean(best) + (cv.se(best) if math.isfinite(cv.se(best)) else 0.0)
    chosen = next(m for m in models if cv.mean(m) <= limit)
    return CrossValidation(cv.fold_rmse, cv.fold_rmse_all, chosen)
