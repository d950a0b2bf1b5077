"""Sound-level metrics of an A-weighted level channel."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass
class SoundLevels:
    """Maximum and equivalent continuous A-weighted level [dB(A)]."""

    lpa_max: float
    lpa_eq: float


def sound_levels(levels: npt.ArrayLike) -> SoundLevels:
    """Return LpA,max and LpAeq = 10 lg(mean(10^(L/10))) of uniformly sampled levels; NaN if empty."""
    arr = np.asarray(levels, dtype=np.float64)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return SoundLevels(math.nan, math.nan)
    peak = float(arr.max())
    eq = peak + 10.0 * math.log10(float(np.mean(10.0 ** ((arr - peak) / 10.0))))
    return SoundLevels(peak, eq)
