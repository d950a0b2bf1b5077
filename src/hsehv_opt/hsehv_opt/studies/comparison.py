"""Table-5-style comparison of algorithms over seeds: HV, GD, spacing, evaluations, wall time."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from hsehv_opt.algorithms import GASettings, run_moga
from hsehv_opt.indicators import generational_distance, hypervolume, spacing
from hsehv_opt.problem import DesignProblem
from hsehv_opt.workflow import search_problem


@dataclass
class ComparisonRow:
    """Averages over the seeds of one algorithm."""

    algorithm: str
    runs: int
    hv_mean: float
    hv_std: float
    hv_ratio_mean: float
    gd_mean: float
    spacing_mean: float
    evaluations: float
    time_mean_s: float
    time_std_s: float


def compare_algorithms(
    problem: DesignProblem,
    reference_front: np.ndarray,
    reference_point: np.ndarray,
    algorithms: Iterable[str],
    seeds: Iterable[int],
    base: GASettings = GASettings(),  # noqa: B008 - frozen dataclass
) -> list[ComparisonRow]:
    """Run every algorithm with every seed on ``problem`` and summarise (one row per algorithm).

    MOEA/D is run on a penalised, range-scaled copy of the problem (it accepts no constraints).
    """
    ref_hv = hypervolume(reference_front, reference_point)
    rows = []
    seeds = list(seeds)
    for name in algorithms:
        prob = search_problem(problem, reference_front, name)
        hv, gd, sp, ev, tm = [], [], [], [], []
        for seed in seeds:
            res = run_moga(prob, dataclasses.replace(base, algorithm=name, seed=int(seed)))
            ok = np.all(problem.constraints(res.X) <= 0, axis=1)
            F = problem.objectives(res.X[ok]) if name == 'moead' else res.F[ok]
            hv.append(hypervolume(F, reference_point))
            gd.append(generational_distance(F, reference_front))
            sp.append(spacing(F))
            ev.append(res.evaluations)
            tm.append(res.wall_s)
        rows.append(
            ComparisonRow(
                name,
                len(seeds),
                float(np.mean(hv)),
                float(np.std(hv)),
                float(np.mean(hv) / ref_hv),
                float(np.mean(gd)),
                float(np.mean(sp)),
                float(np.mean(ev)),
                float(np.mean(tm)),
                float(np.std(tm)),
            )
        )
    return rows
