"""NSGA-II on plain arrays, assembled from pymoo's function-level building blocks.

The same operators and survival as :class:`pymoo.algorithms.moo.nsga2.NSGA2` (SBX ``cross_sbx``,
polynomial mutation ``mut_pm``, pymoo's non-dominated sorting and crowding distance, binary
tournament by constraint violation, dominance, then crowding), without pymoo's per-individual
objects, which cost ~10 ms per generation. Differences (stated): the initial population is a
uniform random sample as pymoo's ``FloatRandomSampling``, and duplicates are not eliminated (the
archive of :func:`hsehv_opt.algorithms.run_moga` is duplicate-free).
"""

from __future__ import annotations

import numpy as np
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import cross_sbx
from pymoo.operators.mutation.pm import mut_pm
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

_NDS = NonDominatedSorting()


def _evaluate(problem: Problem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, constraint violation) of the rows of ``X`` through pymoo's public ``Problem.evaluate``."""
    out = problem.evaluate(X, return_as_dictionary=True)
    F = np.asarray(out['F'], float)
    G = out.get('G')
    cv = np.zeros(len(X)) if G is None else np.maximum(np.asarray(G, float), 0.0).sum(axis=1)
    return F, cv


def _crowding(F: np.ndarray) -> np.ndarray:
    if len(F) <= 2:
        return np.full(len(F), np.inf)
    return calc_crowding_distance(F)


def survive(F: np.ndarray, cv: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices of the ``n`` survivors with their rank and crowding (feasible first)."""
    feas = np.flatnonzero(cv <= 0.0)
    infeas = np.flatnonzero(cv > 0.0)
    rank = np.full(len(F), np.iinfo(np.int64).max, dtype=np.int64)
    crowd = np.zeros(len(F))
    chosen: list[np.ndarray] = []
    left = n
    if len(feas):
        fronts = _NDS.do(F[feas], n_stop_if_ranked=n)
        for r, front in enumerate(fronts):
            idx = feas[np.asarray(front, dtype=int)]
            cd = _crowding(F[idx])
            rank[idx] = r
            crowd[idx] = cd
            if len(idx) <= left:
                chosen.append(idx)
                left -= len(idx)
            else:
                order = np.argsort(-cd, kind='stable')[:left]
                chosen.append(idx[order])
                left = 0
            if left == 0:
                break
    if left > 0 and len(infeas):
        chosen.append(infeas[np.argsort(cv[infeas], kind='stable')[:left]])
    sel = np.concatenate(chosen) if chosen else np.arange(0)
    return sel, rank[sel], crowd[sel]


def _tournament(F, cv, rank, crowd, n_select: int, rng: np.random.Generator) -> np.ndarray:
    """Binary tournaments (pymoo NSGA-II rules: CV, then dominance, then crowding, then random)."""
    n = len(F)
    reps = int(np.ceil(2 * n_select / n))
    perm = np.concatenate([rng.permutation(n) for _ in range(reps)])[: 2 * n_select]
    a, b = perm[0::2], perm[1::2]
    fa, fb = F[a], F[b]
    a_dom = np.all(fa <= fb, axis=1) & np.any(fa < fb, axis=1)
    b_dom = np.all(fb <= fa, axis=1) & np.any(fb < fa, axis=1)
    win = np.where(rng.random(len(a)) < 0.5, a, b)
    win = np.where(crowd[a] > crowd[b], a, np.where(crowd[b] > crowd[a], b, win))
    win = np.where(a_dom, a, np.where(b_dom, b, win))
    inf = (cv[a] > 0) | (cv[b] > 0)
    win = np.where(inf & (cv[a] < cv[b]), a, np.where(inf & (cv[b] < cv[a]), b, win))
    return win


class ArrayNSGA2:
    """Generation-by-generation NSGA-II with ``setup``-free ``step()`` (see module docstring)."""

    def __init__(
        self,
        problem: Problem,
        *,
        pop_size: int,
        crossover: float,
        mutation: float,
        sbx_eta: float,
        pm_eta: float,
        seed: int,
    ) -> None:
        self.problem = problem
        self.n = int(pop_size)
        self.pc = float(crossover)
        self.pm = float(mutation)
        self.sbx_eta = float(sbx_eta)
        self.pm_eta = float(pm_eta)
        self.rng = np.random.default_rng(int(seed))
        self.xl = np.asarray(problem.xl, float)
        self.xu = np.asarray(problem.xu, float)
        self.n_gen = 0
        self.n_eval = 0
        self.X = self.F = self.cv = self.rank = self.crowd = None

    def _initialise(self) -> None:
        X = self.xl + self.rng.random((self.n, len(self.xl))) * (self.xu - self.xl)
        F, cv = _evaluate(self.problem, X)
        self.n_eval += len(X)
        sel, self.rank, self.crowd = survive(F, cv, self.n)
        self.X, self.F, self.cv = X[sel], F[sel], cv[sel]

    def _offspring(self) -> np.ndarray:
        n_mat = (self.n + 1) // 2
        win = _tournament(self.F, self.cv, self.rank, self.crowd, 2 * n_mat, self.rng)
        parents = self.X[win].reshape(n_mat, 2, -1).transpose(1, 0, 2).copy()
        do = self.rng.random(n_mat) < self.pc
        Q = parents.copy()
        if np.any(do):
            m = int(do.sum())
            eta = np.full((m, 1), self.sbx_eta)
            prob_var = np.full((m, 1), 0.5)
            prob_bin = np.full((m, 1), 0.5)
            Q[:, do] = cross_sbx(
                parents[:, do], self.xl, self.xu, eta, prob_var, prob_bin, random_state=self.rng
            )
        off = Q.reshape(-1, Q.shape[-1])[: self.n]
        off = mut_pm(
            off,
            self.xl,
            self.xu,
            np.full(len(off), self.pm_eta),
            np.full(len(off), self.pm),
            False,
            random_state=self.rng,
        )
        return np.clip(off, self.xl, self.xu)

    def step(self) -> None:
        """One generation (the first call builds and evaluates the initial population)."""
        if self.X is None:
            self._initialise()
        else:
            off = self._offspring()
            Fo, cvo = _evaluate(self.problem, off)
            self.n_eval += len(off)
            X = np.vstack([self.X, off])
            F = np.vstack([self.F, Fo])
            cv = np.concatenate([self.cv, cvo])
            sel, self.rank, self.crowd = survive(F, cv, self.n)
            self.X, self.F, self.cv = X[sel], F[sel], cv[sel]
        self.n_gen += 1
