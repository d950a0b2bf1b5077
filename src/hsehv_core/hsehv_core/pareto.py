"""Two-objective fronts: the non-dominated filter and the choice of one design (eq 35-36 of the paper).

One home for hsehv_opt (the guide-system optimiser) and hsehv_control (the controller tuning), so that
neither package needs the other for it. Errors are :class:`ValueError` with one line (hsehv_opt's
configuration wraps the weight check in its own InvalidInputError).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def nondominated_2d(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of a 2-objective matrix (minimisation), sorted by f0.

    Vectorised (millions of points); of exact duplicates only the first is kept."""
    F = np.asarray(F, float)
    order = np.lexsort((F[:, 1], F[:, 0]))
    f1 = F[order, 1]
    prev_min = np.concatenate([[np.inf], np.minimum.accumulate(f1)[:-1]])
    return order[f1 < prev_min]


def validate_weight(weight: float) -> float:
    """lambda of eq 36 must lie strictly inside (0, 1) (ValueError)."""
    w = float(weight)
    if not np.isfinite(w) or not 0.0 < w < 1.0:
        msg = f'weight lambda must be in (0, 1), got {weight!r}'
        raise ValueError(msg)
    return w


def minmax_normalise(F: np.ndarray) -> np.ndarray:
    """Eq 35 column by column; a constant column maps to 0."""
    F = np.asarray(F, float)
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return (F - lo) / span


def comprehensive_values(F: np.ndarray, weight: float = 0.6) -> np.ndarray:
    """Eq 36: mu_i = lambda u'_i + (1 - lambda) v'_i for a 2-objective front.

    With three objectives the remaining weight (1 - lambda) is split equally over d2 and d3.
    """
    w = validate_weight(weight)
    N = minmax_normalise(F)
    if N.shape[1] == 2:
        return w * N[:, 0] + (1.0 - w) * N[:, 1]
    rest = (1.0 - w) / (N.shape[1] - 1)
    return w * N[:, 0] + rest * N[:, 1:].sum(axis=1)


@dataclass(frozen=True)
class Selection:
    """The chosen front member."""

    index: int
    mu: float
    mu_all: np.ndarray


def select(F: np.ndarray, weight: float = 0.6) -> Selection:
    """Index of the front member with the smallest comprehensive value (ties: smallest d1)."""
    F = np.asarray(F, float)
    if F.ndim != 2 or len(F) == 0:
        msg = 'cannot select from an empty front'
        raise ValueError(msg)
    mu = comprehensive_values(F, weight)
    order = np.lexsort((F[:, 0], mu))
    return Selection(int(order[0]), float(mu[order[0]]), mu)
