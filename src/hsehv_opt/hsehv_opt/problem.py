"""pymoo problems of the design optimisation, vectorised (one ``_evaluate`` call per population).

Objectives: [d1, d2] or [d1, d2, d3] with d2 = -f1, d3 = -f2 (eq 20, empty car); constraints:
eq 21 at full load, ``threshold - f <= 0``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pymoo.core.problem import Problem

from hsehv_opt.objectives import frequency_constraints, natural_frequencies
from hsehv_opt.space import DesignSpace


class DesignProblem(Problem):
    """min (d1, -f1[, -f2]) over the box of ``space``, s.t. f1, f2 > threshold at full load.

    ``d1`` is any vectorised callable (n, 3) -> (n,): a surrogate's ``predict`` or the true model.
    ``penalty`` > 0 folds the constraint violation into the objectives instead (for MOEA/D, which
    accepts no constraints): F += penalty * max(G, 0).sum(). ``objective_scale`` divides the
    objectives pymoo sees (decomposition methods need comparable ranges); :meth:`unscale` undoes it.
    """

    def __init__(
        self,
        space: DesignSpace,
        d1: Callable[[np.ndarray], np.ndarray],
        *,
        use_d3: bool = False,
        coupled: bool = False,
        threshold: float = 2.0,
        penalty: float = 0.0,
        objective_scale: np.ndarray | None = None,
    ) -> None:
        self.space = space
        self.d1_fn = d1
        self.use_d3 = use_d3
        self.coupled = coupled
        self.threshold = threshold
        self.penalty = penalty
        self.objective_scale = None if objective_scale is None else np.asarray(objective_scale, float)
        super().__init__(
            n_var=3,
            n_obj=3 if use_d3 else 2,
            n_ieq_constr=0 if penalty > 0 else 2,
            xl=space.xl,
            xu=space.xu,
            vtype=float,
        )

    def objectives(self, x: np.ndarray) -> np.ndarray:
        """Objective matrix (n, n_obj) of designs (n, 3)."""
        x = np.atleast_2d(x)
        f1, f2 = natural_frequencies(x, self.space, coupled=self.coupled)
        cols = [np.asarray(self.d1_fn(x), float), -f1]
        if self.use_d3:
            cols.append(-f2)
        return np.column_stack(cols)

    def constraints(self, x: np.ndarray) -> np.ndarray:
        return frequency_constraints(x, self.space, threshold=self.threshold, coupled=self.coupled)

    def _evaluate(self, x, out, *args, **kwargs):
        F = self.objectives(x)
        G = self.constraints(x)
        if self.penalty > 0:
            F = F + self.penalty * np.maximum(G, 0.0).sum(axis=1, keepdims=True)
        else:
            out['G'] = G
        if self.objective_scale is not None:
            F = F / self.objective_scale
        out['F'] = F

    def unscale(self, F: np.ndarray) -> np.ndarray:
        """Objectives as pymoo saw them back to objective units."""
        return F if self.objective_scale is None else np.asarray(F) * self.objective_scale
