"""Figures printed in the paper (Qiu et al. 2020), kept apart from the method, for comparisons.

Units as printed: x1 = k in kN/m, x2 = c in N s/m, x3 = L in m (see docs/paper-notes).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hsehv_opt.space import from_paper_units

#: Eq 31 as printed, eq 31 term order (x1^2, x2^2, x3^2, x1x2, x1x3, x2x3, x1, x2, x3, 1).
#: The x2 coefficient (index 7) is a misprint: a least-squares fit of Table 2 gives about -3.4745e-4.
EQ31_PRINTED = np.array([-2.4532e-6, 6.1802e-9, 0.1149, -6.7550e-8, -5.7386e-4, 4.3632e-5,
                         6.1695e-3, -6.1694e-4, -1.7542, 6.5734])
EQ31_MISPRINTED_INDEX = 7
#: Eq 32 (d3 = p1 d2 + p2).
EQ32_P1, EQ32_P2 = 1.431, -0.0423
#: Eq 37: the paper's chosen design (k kN/m, c, L) and its surrogate objectives (d1, d2).
EQ37_DESIGN_PAPER_UNITS = (228.84, 4754.9, 6.7)
EQ37_OBJECTIVES = (0.184, -3.89)
#: Table 4 loads [kg].
TABLE4_LOADS = (0.0, 400.0, 800.0, 1200.0, 1600.0)


@dataclass(frozen=True)
class Table2:
    """The 30 LHS samples of Table 2: designs in SI and in the paper's units, and d1, d2, d3."""

    x_paper: np.ndarray  #: (30, 3) x1 [kN/m], x2 [N s/m], x3 [m]
    d1: np.ndarray  #: [m/s^2]
    d2: np.ndarray  #: [Hz]
    d3: np.ndarray  #: [Hz]

    @property
    def x_si(self) -> np.ndarray:
        return from_paper_units(self.x_paper)


def load_table2(path: str | Path | None = None) -> Table2:
    """Table 2 as printed (from :data:`hsehv_sim.paper.TABLE2`), or read from a CSV ``path`` with the
    columns x1_kN_m, x2_N_s_m, x3_m, d1_m_s2, d2_Hz, d3_Hz."""
    if path is None:
        from hsehv_sim.paper import TABLE2

        arr = np.array(TABLE2, dtype=float)
        return Table2(arr[:, :3], arr[:, 3], arr[:, 4], arr[:, 5])
    rows = list(csv.DictReader(Path(path).read_text().splitlines()))
    arr = np.array([[float(r["x1_kN_m"]), float(r["x2_N_s_m"]), float(r["x3_m"]),
                     float(r["d1_m_s2"]), float(r["d2_Hz"]), float(r["d3_Hz"])] for r in rows])
    return Table2(arr[:, :3], arr[:, 3], arr[:, 4], arr[:, 5])
