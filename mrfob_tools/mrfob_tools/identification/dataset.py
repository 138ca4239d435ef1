"""The samples the fits use, from one or more records, with their held-out folds.

Cross-validation holds out whole stretches of time, not single samples: neighbouring samples
are filtered together and nearly repeat each other, so a randomly held-out sample would be
predicted from its neighbours and say nothing about the model. Each record is cut into blocks
of ``block`` seconds; block i belongs to fold i mod K, so every fold has stretches from all over
the protocol (slow and fast plateaus, both directions, reversals).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mrfob_tools.identification.errors import IdentificationError
from mrfob_tools.identification.signals import Signals

__all__ = ['Dataset', 'build_dataset']


@dataclass(frozen=True)
class Dataset:
    """Fit samples of all records, concatenated (``record``, ``index`` locate each one)."""

    signals: tuple[Signals, ...]
    v: np.ndarray  # theta' [rad/s]
    a: np.ndarray  # theta'' [rad/s^2]
    F: np.ndarray  # tau_m - tau_e [N m]
    moving: np.ndarray  # bool: static friction models apply
    record: np.ndarray  # index into ``signals``
    index: np.ndarray  # sample index within its record
    fold: np.ndarray  # held-out fold 0..n_folds-1
    n_folds: int

    @property
    def size(self) -> int:
        """Number of samples."""
        return int(self.v.size)


def build_dataset(signals: Sequence[Signals], *, n_folds: int = 5,
                  block: float = 2.0) -> Dataset:
    """Collect the fit samples of ``signals`` and assign folds (blocks of ``block`` s)."""
    parts = []
    offset = 0
    for r, s in enumerate(signals):
        idx = np.flatnonzero(s.fit)
        blocks = np.floor(s.t[idx] / block).astype(np.int64) + offset
        offset = int(blocks.max()) + 1 if idx.size else offset
        parts.append((r, idx, blocks))
    if not parts or sum(p[1].size for p in parts) == 0:
        msg = 'no usable samples (every sample saturated, timed out or at a record edge)'
        raise IdentificationError(msg)
    record = np.concatenate([np.full(p[1].size, p[0]) for p in parts])
    index = np.concatenate([p[1] for p in parts])
    fold = np.concatenate([p[2] for p in parts]) % n_folds

    def gather(name):
        return np.concatenate([getattr(signals[r], name)[idx] for r, idx, _ in parts])

    return Dataset(signals=tuple(signals), v=gather('v'), a=gather('a'), F=gather('F'),
                   moving=gather('moving'), record=record, index=index, fold=fold,
                   n_folds=n_folds)
