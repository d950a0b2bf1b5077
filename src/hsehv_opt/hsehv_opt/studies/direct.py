"""Direct optimisation of the true model (NSGA-II etc. with the batch simulator as objective) and
how far the surrogate's optimum lies from it."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from hsehv_opt.algorithms import MogaResult, run_moga
from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import InvalidInputError
from hsehv_opt.indicators import dense_reference_front, generational_distance, hypervolume, reference_point
from hsehv_opt.objectives import TrueModel
from hsehv_opt.problem import DesignProblem
from hsehv_opt.selection import select
from hsehv_opt.space import check_designs
from hsehv_opt.studies.sweep import evaluate

#: Grid of the true model's reference front (each point one simulator evaluation).
TRUE_REFERENCE_GRID = (121, 31, 11)


@dataclass
class DirectResult:
    """NSGA-II (or another algorithm) run on the true model."""

    moga: MogaResult
    chosen_x: np.ndarray
    chosen_F: np.ndarray
    chosen_mu: float
    reference_front: np.ndarray
    reference_point: np.ndarray
    hypervolume: float
    reference_hypervolume: float
    true_evaluations: int
    wall_s: float

    @property
    def hv_ratio(self) -> float:
        return self.hypervolume / self.reference_hypervolume


class ClusterTrueModel(TrueModel):
    """The true model with every batch of designs split into chunks evaluated on a Dask client.

    Each design's d1 depends on that design only, so the values are the bits a local
    :class:`TrueModel` gives (the GA run on them takes the same path for the same seed).
    """

    def __init__(self, space, objective, settings, client, *, chunk: int | None = None) -> None:
        super().__init__(space, objective, settings)
        self.client = client
        self.chunk = chunk

    def d1(self, x: np.ndarray, load: float | np.ndarray = 0.0) -> np.ndarray:
        x = check_designs(x)
        if np.any(x[:, 2] - self.space.fixed.l2 <= 0.0):
            raise InvalidInputError('every design needs L > l2 (l1 = L - l2 > 0)')
        loads = np.broadcast_to(np.asarray(load, float), (len(x),))
        chunk = self.chunk
        if chunk is None:  # two tasks per worker, so that a slow worker does not hold the generation
            workers = max(1, len(self.client.scheduler_info().get('workers', {})))
            chunk = max(1, -(-len(x) // (2 * workers)))
        out = evaluate(self.space, self.objective, self.settings, x, loads, client=self.client, chunk=chunk)
        self.evaluations += len(x)
        return out


def _model(cfg: OptimiserConfig, client=None) -> TrueModel:
    if client is None:
        return TrueModel(cfg.space(), cfg.objective, cfg.simulation())
    return ClusterTrueModel(cfg.space(), cfg.objective, cfg.simulation(), client)


def true_problem(cfg: OptimiserConfig, model: TrueModel) -> DesignProblem:
    return DesignProblem(
        cfg.space(), model.d1, use_d3=False, coupled=cfg.coupled_frequencies, threshold=cfg.min_frequency
    )


def true_reference(cfg: OptimiserConfig, grid=TRUE_REFERENCE_GRID, *, client=None):
    """Dense reference front of the true model (grid + two densify rounds, batch evaluations;
    on the Dask ``client`` when given)."""
    model = _model(cfg, client)
    p = true_problem(cfg, model)
    X, F = dense_reference_front(
        p.objectives, p.constraints, cfg.space(), grid, densify_rounds=2, densify_points=4
    )
    return X, F, model.evaluations


def direct_optimise(
    config: OptimiserConfig, *, reference=None, progress=None, cancel=None, client=None
) -> DirectResult:
    """Run the configured GA on the true model; ``reference`` = (X, F, n) from :func:`true_reference`.

    ``client``: a ``distributed.Client``; the true-model evaluations (reference front and every
    generation) run on its workers, with the same result as locally.
    """
    cfg = config
    t0 = time.perf_counter()
    if reference is None:
        reference = true_reference(cfg, client=client)
    _, ref_F, ref_evals = reference
    ref_pt = reference_point(ref_F)
    model = _model(cfg, client)
    p = true_problem(cfg, model)
    moga = run_moga(
        p,
        cfg.ga(),
        hypervolume=lambda F: hypervolume(F, ref_pt),
        progress=progress,
        cancel=cancel,
        record_every=max(cfg.hv_every, 10),
    )
    sel = select(moga.F, cfg.weight)
    return DirectResult(
        moga,
        moga.X[sel.index],
        moga.F[sel.index],
        sel.mu,
        ref_F,
        ref_pt,
        hypervolume(moga.F, ref_pt),
        hypervolume(ref_F, ref_pt),
        model.evaluations,
        time.perf_counter() - t0,
    )


def surrogate_vs_direct(result, direct: DirectResult, n_check: int = 200) -> dict[str, float]:
    """Distance between the surrogate optimum and the direct optimum, and the surrogate front's
    quality on the true model (its designs re-simulated, HV against the direct run's reference)."""
    space = result.config.space()
    du = space.to_unit(result.chosen_x) - space.to_unit(direct.chosen_x)
    idx = np.unique(
        np.round(np.linspace(0, len(result.front_X) - 1, min(n_check, len(result.front_X)))).astype(int)
    )
    model = TrueModel(space, result.config.objective, result.config.simulation())
    p = true_problem(result.config, model)
    F_true = p.objectives(result.front_X[idx])
    return {
        'chosen_distance_unit': float(np.linalg.norm(du)),
        'chosen_delta_k_n_m': float(result.chosen_x[0] - direct.chosen_x[0]),
        'chosen_delta_c_n_s_m': float(result.chosen_x[1] - direct.chosen_x[1]),
        'chosen_delta_L_m': float(result.chosen_x[2] - direct.chosen_x[2]),
        'chosen_delta_d1_true': float(result.chosen_d1_verified - direct.chosen_F[0]),
        'surrogate_front_true_hv_ratio': hypervolume(F_true, direct.reference_point)
        / direct.reference_hypervolume,
        'surrogate_front_true_gd': generational_distance(F_true, direct.reference_front),
    }
