"""Peak-to-peak measures of a sampled signal."""

from __future__ import annotations

import numpy as np


def max_min(x: np.ndarray) -> float:
    """Maximum minus minimum over the whole window."""
    x = np.asarray(x, dtype=float)
    return float(x.max() - x.min()) if x.size else float('nan')


def local_extrema(x: np.ndarray) -> np.ndarray:
    """Indices of the alternating local maxima and minima (plateaus count once)."""
    x = np.asarray(x, dtype=float)
    if x.size < 3:
        return np.arange(x.size)
    d = np.sign(np.diff(x))
    # carry the last non-zero slope over plateaus
    nz = np.flatnonzero(d)
    if nz.size == 0:
        return np.array([0])
    filled = d[nz][np.searchsorted(nz, np.arange(d.size), side='right').clip(1) - 1]
    turns = np.flatnonzero(filled[1:] != filled[:-1]) + 1
    return turns


def adjacent_peak_to_peak(x: np.ndarray) -> float:
    """Largest difference between a local extremum and the next one of opposite kind."""
    x = np.asarray(x, dtype=float)
    idx = local_extrema(x)
    if idx.size < 2:
        return float('nan')
    return float(np.max(np.abs(np.diff(x[idx]))))
