"""Multi-objective GAs (pymoo 0.6) with the paper's settings, progress reports and a cancel flag.

Operators (stated choice): simulated binary crossover (SBX, eta 15) applied to a mating pair with the
crossover probability, polynomial mutation (PM, eta 20) applied to every offspring with each variable
mutated with the mutation probability. The paper (Sec 5.2) gives population 100, 500 generations,
crossover 0.8, mutation 0.2 and does not say how mutation probability is counted.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pymoo.algorithms.moo.moead import MOEAD
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.moo.sms import SMSEMOA
from pymoo.algorithms.moo.spea2 import SPEA2
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.util.ref_dirs import get_reference_directions

from hsehv_opt.errors import CancelledError, InvalidInputError
from hsehv_opt.indicators import nondominated
from hsehv_opt.nsga2_arrays import ArrayNSGA2

ALGORITHMS = ('nsga2', 'spea2', 'smsemoa', 'moead')
#: "pymoo": pymoo's algorithm objects; "arrays": NSGA-II from pymoo's function-level operators on
#: plain arrays (hsehv_opt.nsga2_arrays), several times faster, NSGA-II only; "auto": arrays for
#: NSGA-II, pymoo for the others.
ENGINES = ('auto', 'pymoo', 'arrays')
MIN_POPULATION = 4


@dataclass(frozen=True)
class GASettings:
    """Algorithm choice and its settings (paper Sec 5.2 defaults)."""

    algorithm: str = 'nsga2'
    population: int = 100
    generations: int = 500
    crossover: float = 0.8
    mutation: float = 0.2
    seed: int = 1
    sbx_eta: float = 15.0
    pm_eta: float = 20.0
    engine: str = 'auto'

    @property
    def resolved_engine(self) -> str:
        """The engine actually used."""
        if self.engine == 'auto':
            return 'arrays' if self.algorithm == 'nsga2' else 'pymoo'
        return self.engine

    def __post_init__(self) -> None:
        """Raise :class:`InvalidInputError` with the first unusable setting."""
        if self.algorithm not in ALGORITHMS:
            raise InvalidInputError(
                f'unknown algorithm {self.algorithm!r}; choose one of {", ".join(ALGORITHMS)}'
            )
        if int(self.population) != self.population or self.population < MIN_POPULATION:
            raise InvalidInputError(
                f'population must be an integer >= {MIN_POPULATION}, got {self.population!r}'
            )
        if int(self.generations) != self.generations or self.generations < 1:
            raise InvalidInputError(f'generations must be an integer >= 1, got {self.generations!r}')
        for name in ('crossover', 'mutation'):
            v = float(getattr(self, name))
            if not np.isfinite(v) or not 0.0 <= v <= 1.0:
                raise InvalidInputError(f'{name} probability must be in [0, 1], got {v!r}')
        for name in ('sbx_eta', 'pm_eta'):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0.0:
                raise InvalidInputError(f'{name} must be finite and > 0, got {v!r}')
        if self.engine not in ENGINES:
            raise InvalidInputError(f'unknown engine {self.engine!r}; choose one of {ENGINES}')
        if self.engine == 'arrays' and self.algorithm != 'nsga2':
            raise InvalidInputError("engine 'arrays' implements nsga2 only")
        if int(self.seed) != self.seed or self.seed < 0:
            raise InvalidInputError(f'seed must be an integer >= 0, got {self.seed!r}')


def make_algorithm(settings: GASettings, n_obj: int):
    """A configured pymoo algorithm object."""
    crossover = SBX(prob=settings.crossover, eta=settings.sbx_eta)
    mutation = PM(prob=1.0, prob_var=settings.mutation, eta=settings.pm_eta)
    pop = int(settings.population)
    if settings.algorithm == 'nsga2':
        return NSGA2(pop_size=pop, crossover=crossover, mutation=mutation, eliminate_duplicates=True)
    if settings.algorithm == 'spea2':
        return SPEA2(pop_size=pop, crossover=crossover, mutation=mutation, eliminate_duplicates=True)
    if settings.algorithm == 'smsemoa':
        return SMSEMOA(pop_size=pop, crossover=crossover, mutation=mutation, eliminate_duplicates=True)
    if n_obj == 2:
        ref_dirs = get_reference_directions('uniform', 2, n_partitions=pop - 1)
    else:
        ref_dirs = get_reference_directions('energy', n_obj, pop, seed=settings.seed)
    return MOEAD(
        ref_dirs,
        n_neighbors=min(15, pop - 1),
        prob_neighbor_mating=0.7,
        crossover=crossover,
        mutation=mutation,
    )


@dataclass
class Progress:
    """One generation's report."""

    generation: int
    generations: int
    evaluations: int
    hypervolume: float
    elapsed: float


@dataclass
class MogaResult:
    """Final population's non-dominated feasible set and the run's figures."""

    X: np.ndarray  #: Pareto set (n, 3), SI: non-dominated feasible archive of every generation
    F: np.ndarray  #: front (n, n_obj)
    evaluations: int
    generations: int
    wall_s: float
    history: list[Progress] = field(default_factory=list)
    algorithm: str = 'nsga2'


def run_moga(
    problem: Problem,
    settings: GASettings,
    *,
    hypervolume: Callable[[np.ndarray], float] | None = None,
    progress: Callable[[Progress], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    record_every: int = 1,
    use_archive: bool = True,
) -> MogaResult:
    """Run the GA generation by generation (pymoo's setup/has_next/next loop).

    After each generation ``cancel()`` is checked (True raises :class:`CancelledError`), the
    hypervolume of the current front is computed with ``hypervolume`` (every ``record_every``
    generations and at the end) and ``progress`` is called.

    With ``use_archive`` (default) the returned front is the non-dominated feasible set of all
    populations seen (an external archive, so a 100-member population still yields a dense front);
    otherwise it is the final population's optimum as pymoo reports it.
    """
    if settings.resolved_engine == 'arrays':
        return _run_arrays(problem, settings, hypervolume, progress, cancel, record_every)
    t0 = time.perf_counter()
    algo = make_algorithm(settings, problem.n_obj)
    algo.setup(
        problem, termination=('n_gen', int(settings.generations)), seed=int(settings.seed), verbose=False
    )
    history: list[Progress] = []
    arch_x = np.empty((0, problem.n_var))
    arch_f = np.empty((0, problem.n_obj))
    while algo.has_next():
        algo.next()
        arch_x, arch_f = merge_archive(arch_x, arch_f, *_feasible_members(algo.pop))
        if cancel is not None and cancel():
            raise CancelledError(f'cancelled at generation {algo.n_gen}')
        gen = int(algo.n_gen) - 1  # pymoo's counter is one ahead after a step; gen 1 = initial pop
        last = gen >= settings.generations
        if hypervolume is not None and (gen % record_every == 0 or last or gen == 1):
            opt = algo.opt
            F = arch_f if use_archive else _feasible_front(opt)
            F = _unscale(problem, F)
            hv = float(hypervolume(F)) if len(F) else 0.0
            rep = Progress(
                gen, int(settings.generations), int(algo.evaluator.n_eval), hv, time.perf_counter() - t0
            )
            history.append(rep)
            if progress is not None:
                progress(rep)
        elif progress is not None:
            progress(
                Progress(
                    gen,
                    int(settings.generations),
                    int(algo.evaluator.n_eval),
                    float('nan'),
                    time.perf_counter() - t0,
                )
            )
    if use_archive:
        X, F = arch_x, arch_f
    else:
        res = algo.result()
        X = np.atleast_2d(res.X) if res.X is not None else np.empty((0, 3))
        F = np.atleast_2d(res.F) if res.F is not None else np.empty((0, problem.n_obj))
    F = _unscale(problem, F)
    order = np.argsort(F[:, 0]) if len(F) else np.arange(0)
    return MogaResult(
        X[order],
        F[order],
        int(algo.evaluator.n_eval),
        int(algo.n_gen) - 1,
        time.perf_counter() - t0,
        history,
        settings.algorithm,
    )


def _feasible_front(opt) -> np.ndarray:
    if opt is None or len(opt) == 0:
        return np.empty((0, 2))
    F = opt.get('F')
    cv = opt.get('CV')
    if cv is not None and len(cv):
        F = F[np.asarray(cv).ravel() <= 0.0]
    return F


def _feasible_members(pop) -> tuple[np.ndarray, np.ndarray]:
    """(X, F) of the feasible members of a pymoo population."""
    X, F = pop.get('X'), pop.get('F')
    cv = pop.get('CV')
    if cv is not None and len(cv):
        ok = np.asarray(cv).ravel() <= 0.0
        X, F = X[ok], F[ok]
    return X, F


def merge_archive(
    arch_x: np.ndarray, arch_f: np.ndarray, X: np.ndarray, F: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Merge feasible designs ``X`` with objectives ``F`` into the non-dominated archive
    (``arch_x``, ``arch_f``); exact duplicates are dropped."""
    if len(X) == 0:
        return arch_x, arch_f
    X = np.vstack([arch_x, X])
    F = np.vstack([arch_f, F])
    if F.shape[1] != 2:  # the 2-objective filter drops exact duplicates itself
        _, uniq = np.unique(F, axis=0, return_index=True)
        X, F = X[uniq], F[uniq]
    idx = nondominated(F)
    return X[idx], F[idx]


def _unscale(problem: Problem, F: np.ndarray) -> np.ndarray:
    fn = getattr(problem, 'unscale', None)
    return fn(F) if fn is not None else F


def _run_arrays(problem, settings, hypervolume, progress, cancel, record_every) -> MogaResult:
    t0 = time.perf_counter()
    algo = ArrayNSGA2(
        problem,
        pop_size=settings.population,
        crossover=settings.crossover,
        mutation=settings.mutation,
        sbx_eta=settings.sbx_eta,
        pm_eta=settings.pm_eta,
        seed=settings.seed,
    )
    history: list[Progress] = []
    arch_x = np.empty((0, problem.n_var))
    arch_f = np.empty((0, problem.n_obj))
    total = int(settings.generations)
    for gen in range(1, total + 1):
        algo.step()
        ok = algo.cv <= 0.0
        arch_x, arch_f = merge_archive(arch_x, arch_f, algo.X[ok], algo.F[ok])
        if cancel is not None and cancel():
            raise CancelledError(f'cancelled at generation {gen}')
        hv = float('nan')
        if hypervolume is not None and (gen % record_every == 0 or gen == total or gen == 1):
            hv = float(hypervolume(_unscale(problem, arch_f))) if len(arch_f) else 0.0
            history.append(Progress(gen, total, algo.n_eval, hv, time.perf_counter() - t0))
        if progress is not None:
            progress(Progress(gen, total, algo.n_eval, hv, time.perf_counter() - t0))
    F = _unscale(problem, arch_f)
    order = np.argsort(F[:, 0]) if len(F) else np.arange(0)
    return MogaResult(arch_x[order], F[order], algo.n_eval, total, time.perf_counter() - t0, history, 'nsga2')
