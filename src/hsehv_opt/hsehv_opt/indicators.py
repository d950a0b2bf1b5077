"""Quality indicators of fronts: hypervolume, generational distance, spacing, dense reference front.

Reference point (stated rule): the nadir of the dense reference front plus 10 % of its range in each
objective, fixed before the search so that every generation, algorithm and seed is measured alike.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pymoo.indicators.gd import GD
from pymoo.indicators.hv import HV
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
from scipy.spatial import cKDTree

from hsehv_core.pareto import nondominated_2d  # its home; importable here too
from hsehv_opt.space import DesignSpace

REFERENCE_MARGIN = 0.1


def nondominated(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows (any number of objectives)."""
    F = np.asarray(F, float)
    if len(F) == 0:
        return np.array([], dtype=int)
    if F.shape[1] == 2:
        return nondominated_2d(F)
    return np.asarray(NonDominatedSorting().do(F, only_non_dominated_front=True), dtype=int)


def reference_point(front: np.ndarray, margin: float = REFERENCE_MARGIN) -> np.ndarray:
    """Nadir of ``front`` plus ``margin`` times its range (a floor of 1e-9 per objective)."""
    front = np.asarray(front, float)
    lo, hi = front.min(axis=0), front.max(axis=0)
    return hi + margin * np.maximum(hi - lo, 1e-9)


def hypervolume(F: np.ndarray, ref_point: np.ndarray) -> float:
    """Hypervolume of ``F`` dominated up to ``ref_point`` (pymoo HV); points beyond it count 0."""
    F = np.asarray(F, float)
    if len(F) == 0:
        return 0.0
    F = F[np.all(F < ref_point, axis=1)]
    if len(F) == 0:
        return 0.0
    return float(HV(ref_point=np.asarray(ref_point, float))(F))


def generational_distance(F: np.ndarray, reference_front: np.ndarray) -> float:
    """GD as eq 39: sqrt(mean r_i^2), r_i the Euclidean distance (objective units) of each point of
    ``F`` to the nearest point of ``reference_front`` (k-d tree; pymoo's GD is the mean of r_i)."""
    F = np.asarray(F, float)
    if len(F) == 0:
        return float('nan')
    r, _ = cKDTree(np.asarray(reference_front, float)).query(F)
    return float(np.sqrt(np.mean(r**2)))


def generational_distance_pymoo(F: np.ndarray, reference_front: np.ndarray) -> float:
    """pymoo's GD (mean nearest distance), for comparison with other pymoo-based studies."""
    return float(GD(np.asarray(reference_front, float))(np.asarray(F, float)))


def spacing(F: np.ndarray) -> float:
    """Schott's spacing: standard deviation of each point's L1 distance to its nearest neighbour."""
    F = np.asarray(F, float)
    if len(F) < 2:
        return float('nan')
    d, _ = cKDTree(F).query(F, k=2, p=1)  # column 0 is the point itself
    nn = d[:, 1]
    return float(np.sqrt(np.sum((nn - nn.mean()) ** 2) / (len(F) - 1)))


def design_grid(space: DesignSpace, shape: tuple[int, int, int]) -> np.ndarray:
    """Full factorial grid of the design space, (prod(shape), 3)."""
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(space.xl, space.xu, shape)]
    return np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, 3)


def dense_reference_front(
    objectives: Callable[[np.ndarray], np.ndarray],
    constraints: Callable[[np.ndarray], np.ndarray],
    space: DesignSpace,
    shape: tuple[int, int, int] = (1001, 101, 41),
    chunk: int = 200_000,
    densify_rounds: int = 2,
    densify_points: int = 8,
) -> tuple[np.ndarray, np.ndarray]:
    """Non-dominated feasible set of a full factorial grid, densified: (X, F), sorted by f0.

    The grid's front is refined ``densify_rounds`` times by evaluating ``densify_points`` designs
    on each segment between neighbouring front designs.
    Evaluates ``objectives`` and ``constraints`` chunk by chunk (vectorised callables).
    """
    grid = design_grid(space, shape)
    keep_x, keep_f = [], []
    for start in range(0, len(grid), chunk):
        xs = grid[start : start + chunk]
        fs = objectives(xs)
        feas = np.all(constraints(xs) <= 0.0, axis=1)
        xs, fs = xs[feas], fs[feas]
        if len(xs) == 0:
            continue
        idx = nondominated(fs)
        keep_x.append(xs[idx])
        keep_f.append(fs[idx])
    if not keep_x:
        return np.empty((0, 3)), np.empty((0, 2))
    X, F = np.vstack(keep_x), np.vstack(keep_f)
    idx = nondominated(F)
    X, F = X[idx], F[idx]
    for _ in range(densify_rounds):
        X, F = _densify(X, F, objectives, constraints, space, densify_points)
    order = np.argsort(F[:, 0])
    return X[order], F[order]


def _densify(X, F, objectives, constraints, space, n_between):
    """Add designs on segments between neighbours of the front (in design space) and refilter."""
    if len(X) < 2:
        return X, F
    order = np.argsort(F[:, 0])
    Xs = X[order]
    t = np.linspace(0.0, 1.0, n_between + 2)[1:-1]
    new = Xs[:-1, None, :] * (1.0 - t)[None, :, None] + Xs[1:, None, :] * t[None, :, None]
    new = np.clip(new.reshape(-1, 3), space.xl, space.xu)
    fn = objectives(new)
    ok = np.all(constraints(new) <= 0.0, axis=1)
    X = np.vstack([X, new[ok]])
    F = np.vstack([F, fn[ok]])
    idx = nondominated(F)
    return X[idx], F[idx]
