"""The paper's Table 2 as optimisation data: its 30 samples, and the report that refits eq 31 and
eq 32 to them and optimises the fitted surrogate (``python -m hsehv_opt table2``).

The printed numbers themselves live in :mod:`hsehv_sim.paper`. Units as printed: x1 = k in kN/m,
x2 = c in N s/m, x3 = L in m.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hsehv_opt.algorithms import GASettings, run_moga
from hsehv_opt.objectives import d3_linear_fit, natural_frequencies
from hsehv_opt.problem import DesignProblem
from hsehv_opt.selection import select
from hsehv_opt.space import DesignSpace, from_paper_units, to_paper_units
from hsehv_opt.surrogate import PAPER_TERM_NAMES, Surrogate
from hsehv_sim.paper import (
    EQ31_MISPRINTED_INDEX,
    EQ31_PRINTED,
    EQ32_P1,
    EQ32_P2,
    EQ37_DESIGN_PAPER_UNITS,
    EQ37_OBJECTIVES,
    TABLE2,
)


@dataclass(frozen=True)
class Table2:
    """The 30 LHS samples of Table 2: designs in SI and in the paper's units, and d1, d2, d3."""

    x_paper: np.ndarray  #: (30, 3) x1 [kN/m], x2 [N s/m], x3 [m]
    d1: np.ndarray  #: [m/s^2]
    d2: np.ndarray  #: [Hz]
    d3: np.ndarray  #: [Hz]

    @property
    def x_si(self) -> np.ndarray:
        """The designs in SI units (k [N/m], c [N s/m], L [m]), (30, 3)."""
        return from_paper_units(self.x_paper)


def load_table2(path: str | Path | None = None) -> Table2:
    """Table 2 as printed (from :data:`hsehv_sim.paper.TABLE2`), or read from a CSV ``path`` with the
    columns x1_kN_m, x2_N_s_m, x3_m, d1_m_s2, d2_Hz, d3_Hz."""
    if path is None:
        arr = np.array(TABLE2, dtype=float)
    else:
        rows = list(csv.DictReader(Path(path).read_text().splitlines()))
        arr = np.array(
            [
                [
                    float(r['x1_kN_m']),
                    float(r['x2_N_s_m']),
                    float(r['x3_m']),
                    float(r['d1_m_s2']),
                    float(r['d2_Hz']),
                    float(r['d3_Hz']),
                ]
                for r in rows
            ]
        )
    return Table2(x_paper=arr[:, :3], d1=arr[:, 3], d2=arr[:, 4], d3=arr[:, 5])


def table2_report(*, generations: int = 200, seed: int = 1, weight: float = 0.6) -> dict:
    """Fit Table 2, compare with eq 31, and optimise the fitted surrogate (paper units in output)."""
    t = load_table2()
    space = DesignSpace()
    sur = Surrogate.fit(t.x_si, t.d1, lower=space.lower, upper=space.upper)
    coef = sur.rsm.coefficients_paper()
    terms = [
        {
            'term': n,
            'fit': float(c),
            'eq31_printed': float(p),
            'rel_diff': float(c / p - 1.0),
            'misprint': i == EQ31_MISPRINTED_INDEX,
        }
        for i, (n, c, p) in enumerate(zip(PAPER_TERM_NAMES, coef, EQ31_PRINTED))
    ]
    problem = DesignProblem(space, sur.predict)
    res = run_moga(problem, GASettings(generations=generations, seed=seed))
    sel = select(res.F, weight)
    paper_pt = from_paper_units(
        np.array([EQ37_DESIGN_PAPER_UNITS, [EQ37_DESIGN_PAPER_UNITS[0], 5000.0, 6.7]])
    )
    f1, f2 = natural_frequencies(t.x_si, space)
    p1, p2, r2 = d3_linear_fit(t.d2, t.d3)
    return {
        'coefficients': terms,
        'r2_train': sur.r2(t.x_si, t.d1),
        'eq32': {'p1': p1, 'p2': p2, 'r2': r2, 'paper_p1': EQ32_P1, 'paper_p2': EQ32_P2},
        'd2_rows_matching_eq17': int(np.sum(np.round(-f1, 2) == t.d2)),
        'd3_rows_matching_eq17': int(np.sum(np.round(-f2, 2) == t.d3)),
        'front_ends_paper_units': [to_paper_units(res.X[0]).tolist(), to_paper_units(res.X[-1]).tolist()],
        'front_ends_objectives': [res.F[0].tolist(), res.F[-1].tolist()],
        'chosen_paper_units': to_paper_units(res.X[sel.index]).tolist(),
        'chosen_objectives': res.F[sel.index].tolist(),
        'chosen_mu': sel.mu,
        'weight': weight,
        'paper_eq37_design': list(EQ37_DESIGN_PAPER_UNITS),
        'paper_eq37_objectives': list(EQ37_OBJECTIVES),
        'paper_design_d1_by_fit': float(sur.predict(paper_pt[:1])[0]),
        'same_k_c5000_d1_by_fit': float(sur.predict(paper_pt[1:])[0]),
        'note': "x1 = k in kN/m; eq 31's x2 coefficient is misprinted (fit about -3.4745e-4)",
    }
