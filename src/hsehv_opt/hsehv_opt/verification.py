"""Verification of a chosen design by the true model: d1 and natural frequencies over a load sweep."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from hsehv_opt.objectives import TrueModel, natural_frequencies


@dataclass
class LoadCase:
    """One row of the Table-4-style sweep."""

    load: float  #: [kg]
    d1: float  #: true-model d1 [m/s^2]
    f1_decoupled: float  #: eq 17 [Hz]
    f2_decoupled: float
    f1_coupled: float  #: undamped eigenfrequencies [Hz]
    f2_coupled: float


def load_sweep(model: TrueModel, x: np.ndarray, loads: Sequence[float]) -> list[LoadCase]:
    """d1 and both frequency pairs of design ``x`` at every load (one simulator batch call)."""
    loads = np.asarray(list(loads), float)
    if loads.size == 0:
        return []
    xs = np.repeat(np.atleast_2d(np.asarray(x, float)), len(loads), axis=0)
    d1 = model.d1(xs, load=loads)
    rows = []
    for i, load in enumerate(loads):
        fd = natural_frequencies(xs[i : i + 1], model.space, load=float(load), coupled=False)
        fc = natural_frequencies(xs[i : i + 1], model.space, load=float(load), coupled=True)
        rows.append(
            LoadCase(
                float(load), float(d1[i]), float(fd[0][0]), float(fd[1][0]), float(fc[0][0]), float(fc[1][0])
            )
        )
    return rows


def rows_as_dicts(rows: list[LoadCase]) -> list[dict[str, float]]:
    return [asdict(r) for r in rows]
