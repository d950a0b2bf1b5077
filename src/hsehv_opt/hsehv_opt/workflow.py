"""The whole optimisation from a config: samples -> surrogate -> MOGA -> selection -> verification.

:func:`run` returns a :class:`WorkflowResult`; ``progress(phase, Progress | None)`` and ``cancel()``
hooks let a caller (CLI, ROS node) report and stop a run.

Cancellation: ``cancel()`` is checked between true-model chunks (:mod:`hsehv_opt.evaluation`;
with ``evaluator=WorkerProcess()`` also while a chunk runs), between refine iterations, every
:data:`REFERENCE_CHUNK` surrogate evaluations of the reference front and after every GA generation,
so a cancel takes effect within a fraction of a second in every phase. :func:`check_work` refuses
settings whose single true-model evaluation would be too large to cancel (or to fit in memory).
:meth:`WorkflowResult.problems` lists what makes a finished result untrustworthy (non-finite or
negative d1, R^2 far below the threshold).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hsehv_opt.algorithms import MogaResult, Progress, run_moga
from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import CancelledError, InvalidInputError
from hsehv_opt.evaluation import ChunkedModel, InProcess, WorkerProcess
from hsehv_opt.indicators import (
    dense_reference_front,
    design_grid,
    generational_distance,
    hypervolume,
    nondominated,
    reference_point,
    spacing,
)
from hsehv_opt.objectives import TrueModel, d3_linear_fit, natural_frequencies
from hsehv_opt.problem import DesignProblem
from hsehv_opt.sampling import refine_designs, train_test_designs
from hsehv_opt.selection import select
from hsehv_opt.space import DesignSpace, to_paper_units
from hsehv_opt.surrogate import RefineResult, Surrogate, refine_surrogate
from hsehv_opt.verification import LoadCase, load_sweep, rows_as_dicts
from hsehv_sim.motion import JerkLimitedTrip

PHASES = ('sampling', 'fitting', 'searching', 'verifying', 'done', 'cancelled', 'failed')
ProgressHook = Callable[[str, 'Progress | None'], None]

MAX_SAMPLES_PER_DESIGN = 200_000
"""Largest simulation of one design: time samples of the paper_pp window or of the ISO trip. One
design is simulated without a cancel check; 2e5 trip samples take about 0.5 s and 50 MB here."""
R2_MARGIN = 0.2
"""A test-set R^2 more than this below ``r2_threshold`` makes the result untrustworthy."""


def samples_per_design(cfg: OptimiserConfig) -> int:
    """Time samples of one true-model evaluation under ``cfg`` (0 for the closed-form steady_pp)."""
    sim = cfg.simulation()
    if cfg.objective == 'steady_pp':
        return 0
    if cfg.objective == 'paper_pp':
        return int(round(sim.duration / sim.dt)) + 1

    motion = JerkLimitedTrip(travel=sim.trip_travel, speed=cfg.speed)
    return int(round(motion.duration / sim.trip_dt)) + 1


def check_work(cfg: OptimiserConfig) -> None:
    """Refuse (InvalidInputError) settings whose one-design simulation exceeds the limit."""
    n = samples_per_design(cfg)
    if n > MAX_SAMPLES_PER_DESIGN:
        what = (
            'duration / dt'
            if cfg.objective == 'paper_pp'
            else 'the trip of trip_travel at speed, sampled every trip_dt'
        )
        raise InvalidInputError(
            f'one {cfg.objective} evaluation would simulate {n} samples ({what}); at most '
            f'{MAX_SAMPLES_PER_DESIGN} (cancellation and memory): use a larger time step '
            'or a shorter window'
        )


@dataclass
class WorkflowResult:
    """Everything a run produced (SI units)."""

    config: OptimiserConfig
    objective_note: str
    x_train: np.ndarray
    y_train: np.ndarray
    x_test: np.ndarray
    y_test: np.ndarray
    surrogate: Surrogate
    refine: RefineResult
    r2_train: float
    r2_test: float
    test_max_abs_error: float
    test_rmse: float
    moga: MogaResult
    front_X: np.ndarray
    front_F: np.ndarray
    chosen_index: int
    chosen_mu: float
    chosen_x: np.ndarray
    chosen_F: np.ndarray
    chosen_d1_verified: float
    sweep: list[LoadCase]
    reference_point: np.ndarray
    reference_front: np.ndarray
    hypervolume: float
    reference_hypervolume: float
    gd: float
    spacing: float
    d3_fit: tuple[float, float, float]
    true_evaluations: int
    wall_s: float
    timings: dict[str, float] = field(default_factory=dict)

    def problems(self) -> list[str]:
        """Why this result must not be trusted (empty: none found)."""
        out = []
        cfg = self.config
        if not (np.all(np.isfinite(self.chosen_x)) and np.all(np.isfinite(self.chosen_F))):
            out.append('the chosen design or its objectives are not finite')
        if len(self.front_F) and not np.all(np.isfinite(self.front_F)):
            out.append('the Pareto front holds non-finite objectives')
        d1_front = self.front_F[:, 0] if len(self.front_F) else np.empty(0)
        if np.any(d1_front < 0) or (np.isfinite(self.chosen_F[0]) and self.chosen_F[0] < 0):
            out.append(
                f'the surrogate predicts a negative d1 (down to {float(np.nanmin(d1_front)):.4g} m/s^2) '
                'for a peak-to-peak value: it does not fit the objective'
            )
        if self.sweep and not (np.isfinite(self.chosen_d1_verified) and self.chosen_d1_verified >= 0):
            out.append(f'the true-model d1 of the chosen design is {self.chosen_d1_verified!r}')
        r2 = self.r2_test if len(self.x_test) else self.r2_train
        which = 'test' if len(self.x_test) else 'training'
        if not np.isfinite(r2):
            out.append(f'the {which} R^2 is not finite')
        elif r2 < cfg.r2_threshold - R2_MARGIN:
            out.append(
                f'the {which} R^2 {r2:.3f} is far below the threshold {cfg.r2_threshold:g}: the '
                'surrogate cannot be trusted'
            )
        if not np.isfinite(self.hypervolume):
            out.append('the hypervolume is not finite')
        return out

    @property
    def verified_error(self) -> float:
        """|true d1 - surrogate d1| at the chosen design [m/s^2]."""
        return abs(self.chosen_d1_verified - float(self.chosen_F[0]))

    def to_dict(self, front_limit: int | None = None) -> dict:
        """JSON-ready summary (k also in kN/m where compared with the paper)."""
        F, X = self.front_F, self.front_X
        idx = np.arange(len(F))
        if front_limit is not None and len(F) > front_limit:
            idx = np.unique(np.round(np.linspace(0, len(F) - 1, front_limit)).astype(int))
        front = []
        for i in idx:
            row = {
                'k_n_m': float(X[i, 0]),
                'k_kn_m': float(X[i, 0]) * 1e-3,
                'c_n_s_m': float(X[i, 1]),
                'L_m': float(X[i, 2]),
                'd1': float(F[i, 0]),
                'd2': float(F[i, 1]),
            }
            if F.shape[1] > 2:
                row['d3'] = float(F[i, 2])
            front.append(row)
        chosen = {
            'k_n_m': float(self.chosen_x[0]),
            'k_kn_m': float(self.chosen_x[0]) * 1e-3,
            'c_n_s_m': float(self.chosen_x[1]),
            'L_m': float(self.chosen_x[2]),
            'd1': float(self.chosen_F[0]),
            'd2': float(self.chosen_F[1]),
            'd1_verified': self.chosen_d1_verified,
            'mu': self.chosen_mu,
            'verified_error': self.verified_error,
            'within_test_max_error': bool(self.verified_error <= self.test_max_abs_error),
        }
        if self.chosen_F.shape[0] > 2:
            chosen['d3'] = float(self.chosen_F[2])
        cfg = self.config
        return {
            'objective': cfg.objective,
            'objective_note': self.objective_note,
            'chosen': chosen,
            'front': front,
            'front_size': int(len(F)),
            'surrogate': {
                'kind': self.surrogate.kind,
                'r2_train': self.r2_train,
                'r2_test': self.r2_test,
                'test_max_abs_error': self.test_max_abs_error,
                'test_rmse': self.test_rmse,
                'n_train': int(len(self.x_train)),
                'n_test': int(len(self.x_test)),
                'coefficients': self.surrogate.coefficients(),
                'refine_history': [vars(h) for h in self.refine.history],
                'threshold_reached': self.refine.reached,
            },
            'eq32_fit': {'p1': self.d3_fit[0], 'p2': self.d3_fit[1], 'r2': self.d3_fit[2]},
            'hypervolume': self.hypervolume,
            'reference_point': self.reference_point.tolist(),
            'reference_point_rule': 'nadir of the dense reference front + 10% of its range',
            'reference_hypervolume': self.reference_hypervolume,
            'hv_ratio_to_reference': (
                self.hypervolume / self.reference_hypervolume
                if self.reference_hypervolume > 0
                else float('nan')
            ),
            'gd': self.gd,
            'spacing': self.spacing,
            'algorithm': cfg.algorithm,
            'engine': cfg.ga().resolved_engine,
            'seed': cfg.seed,
            'population': cfg.population,
            'generations': int(self.moga.generations),
            'evaluations': int(self.moga.evaluations),
            'true_evaluations': int(self.true_evaluations),
            'load_sweep': rows_as_dicts(self.sweep),
            'hv_history': [[p.generation, p.evaluations, p.hypervolume] for p in self.moga.history],
            'timings_s': self.timings,
            'wall_s': self.wall_s,
        }


def _noop(phase: str, prog: Progress | None) -> None:
    return None


REFERENCE_CHUNK = 20_000
"""Surrogate evaluations of the reference front between cancel checks."""


def reference_front_for(
    problem: DesignProblem,
    space: DesignSpace,
    grid: tuple[int, int, int],
    *,
    check_cancel: Callable[[], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Dense reference front of a problem (2 objectives: fine grid + densify; 3: 21^3 grid).

    ``check_cancel()`` runs before every :data:`REFERENCE_CHUNK` surrogate evaluations.
    """

    def objectives(xs: np.ndarray) -> np.ndarray:
        parts = []
        for i in range(0, len(xs), REFERENCE_CHUNK):
            if check_cancel is not None:
                check_cancel()
            parts.append(problem.objectives(xs[i : i + REFERENCE_CHUNK]))
        return np.vstack(parts) if parts else np.empty((0, problem.n_obj))

    if problem.n_obj == 2:
        return dense_reference_front(objectives, problem.constraints, space, grid)
    xs = design_grid(space, (21, 21, 21))
    ok = np.all(problem.constraints(xs) <= 0, axis=1)
    xs = xs[ok]
    F = objectives(xs)
    idx = nondominated(F)
    return xs[idx], F[idx]


def search_problem(problem: DesignProblem, ref_F: np.ndarray, algorithm: str) -> DesignProblem:
    """The problem the GA sees: MOEA/D takes no constraints (penalty) and needs objectives of
    comparable range (scaled by the reference front's range); the others take ``problem`` as is."""
    if algorithm != 'moead':
        return problem
    scale = np.maximum(ref_F.max(axis=0) - ref_F.min(axis=0), 1e-9)
    return DesignProblem(
        problem.space,
        problem.d1_fn,
        use_d3=problem.use_d3,
        coupled=problem.coupled,
        threshold=problem.threshold,
        penalty=100.0,
        objective_scale=scale,
    )


def run(
    config: OptimiserConfig,
    *,
    samples: tuple[np.ndarray, np.ndarray] | None = None,
    progress: ProgressHook | None = None,
    cancel: Callable[[], bool] | None = None,
    verify: bool = True,
    evaluator: InProcess | WorkerProcess | None = None,
    model: TrueModel | None = None,
) -> WorkflowResult:
    """Run the whole workflow. ``samples`` = user (x, d1) training data replacing the LHS set
    (the refine loop then never adds simulator samples to it; the test set is still simulated).
    ``evaluator``: where the true model runs (default: in this thread). ``model`` replaces the
    configured true model of d1 (anything with ``d1(x, load)``, ``note``, ``objective`` and
    ``space``, e.g. :class:`hsehv_opt.ride_opt.RideModel`); it is evaluated chunk by chunk too."""
    t0 = time.perf_counter()
    cfg = config
    check_work(cfg)
    hook = progress or _noop
    space = cfg.space()
    timings: dict[str, float] = {}
    phase = ['sampling']

    def check_cancel() -> None:
        if cancel is not None and cancel():
            raise CancelledError(f'cancelled while {phase[0]}')

    hook('sampling', None)
    true_model = model if model is not None else TrueModel(space, cfg.objective, cfg.simulation())
    model = ChunkedModel(true_model, check_cancel, samples_per_design(cfg), evaluator=evaluator)
    x_tr, x_te = train_test_designs(space, cfg.train_samples, cfg.test_samples, cfg.seed)
    if samples is not None:
        x_tr, y_tr = samples
        y_te = model.d1(x_te) if len(x_te) else np.empty(0)
    else:
        y_all = model.d1(np.vstack([x_tr, x_te]))  # one batch call
        y_tr, y_te = y_all[: len(x_tr)], y_all[len(x_tr) :]
    timings['sampling'] = time.perf_counter() - t0
    check_cancel()

    phase[0] = 'fitting'
    hook('fitting', None)
    t1 = time.perf_counter()

    def add_samples(iteration: int) -> tuple[np.ndarray, np.ndarray]:
        check_cancel()
        xn = refine_designs(space, cfg.refine_samples, cfg.seed, iteration)
        return xn, model.d1(xn)

    ref = refine_surrogate(
        x_tr,
        y_tr,
        x_te,
        y_te,
        lower=space.lower,
        upper=space.upper,
        kind=cfg.surrogate,
        r2_threshold=cfg.r2_threshold,
        max_iterations=cfg.max_refine,
        add_samples=None if samples is not None else add_samples,
        sigma=cfg.sigma(),
        log=getattr(true_model, 'surrogate_log', None),
    )
    sur = ref.surrogate
    err = np.abs(sur.predict(x_te) - y_te) if len(x_te) else np.array([np.nan])
    timings['fitting'] = time.perf_counter() - t1
    check_cancel()

    problem = DesignProblem(
        space, sur.predict, use_d3=cfg.use_d3, coupled=cfg.coupled_frequencies, threshold=cfg.min_frequency
    )
    t2 = time.perf_counter()
    _, ref_F = reference_front_for(problem, space, cfg.reference_grid, check_cancel=check_cancel)
    check_cancel()
    if len(ref_F) == 0:
        raise InvalidInputError(
            'no design in the bounds satisfies the frequency constraints '
            f'(f1, f2 > {cfg.min_frequency:g} Hz at full load)'
        )
    ref_pt = reference_point(ref_F)
    ref_hv = hypervolume(ref_F, ref_pt) if problem.n_obj <= 3 else float('nan')
    timings['reference_front'] = time.perf_counter() - t2

    search = search_problem(problem, ref_F, cfg.algorithm)
    phase[0] = 'searching'
    hook('searching', None)
    t3 = time.perf_counter()
    try:
        moga = run_moga(
            search,
            cfg.ga(),
            hypervolume=lambda F: hypervolume(F, ref_pt),
            progress=lambda p: hook('searching', p),
            cancel=cancel,
            record_every=cfg.hv_every,
        )
    except CancelledError as exc:
        raise CancelledError(f'cancelled while searching, {str(exc).removeprefix("cancelled ")}') from None
    timings['search'] = time.perf_counter() - t3
    if len(moga.F) == 0:
        raise InvalidInputError('the search found no feasible design')
    # Constraint-free algorithms (MOEA/D) see a penalised problem: keep feasible members only.
    ok = np.all(problem.constraints(moga.X) <= 0, axis=1)
    front_X, front_F = moga.X[ok], problem.objectives(moga.X[ok])
    sel = select(front_F, cfg.weight)
    chosen_x, chosen_F = front_X[sel.index], front_F[sel.index]
    check_cancel()

    phase[0] = 'verifying'
    hook('verifying', None)
    t4 = time.perf_counter()
    sweep: list[LoadCase] = []
    d1_ver = float('nan')
    if verify:
        loads = [0.0] + [float(v) for v in cfg.verify_loads if v != 0.0]
        sweep = load_sweep(model, chosen_x, loads)
        d1_ver = sweep[0].d1
        sweep = [r for r in sweep if r.load in cfg.verify_loads] or sweep[:1]
    timings['verification'] = time.perf_counter() - t4

    f1, f2 = natural_frequencies(ref.x_train, space, coupled=cfg.coupled_frequencies)
    d3fit = d3_linear_fit(-f1, -f2)
    hv = hypervolume(front_F, ref_pt)
    check_cancel()
    hook('done', None)
    return WorkflowResult(
        config=cfg,
        objective_note=true_model.note,
        x_train=ref.x_train,
        y_train=ref.y_train,
        x_test=x_te,
        y_test=y_te,
        surrogate=sur,
        refine=ref,
        r2_train=sur.r2(ref.x_train, ref.y_train),
        r2_test=sur.r2(x_te, y_te),
        test_max_abs_error=float(np.max(err)),
        test_rmse=float(np.sqrt(np.mean(err**2))),
        moga=moga,
        front_X=front_X,
        front_F=front_F,
        chosen_index=sel.index,
        chosen_mu=sel.mu,
        chosen_x=chosen_x,
        chosen_F=chosen_F,
        chosen_d1_verified=d1_ver,
        sweep=sweep,
        reference_point=ref_pt,
        reference_front=ref_F,
        hypervolume=hv,
        reference_hypervolume=ref_hv,
        gd=generational_distance(front_F, ref_F) if problem.n_obj == ref_F.shape[1] else float('nan'),
        spacing=spacing(front_F),
        d3_fit=d3fit,
        true_evaluations=model.evaluations,
        wall_s=time.perf_counter() - t0,
        timings=timings,
    )


def evaluate_design(
    config: OptimiserConfig, x: np.ndarray, load: float = 0.0, surrogate: Surrogate | None = None
) -> dict[str, float]:
    """One design by the true model (and ``surrogate`` if given): d1 and both frequency pairs."""
    cfg = config
    space = cfg.space()
    x = np.asarray(x, float).reshape(1, 3)
    if not np.all(np.isfinite(x)) or not np.isfinite(load) or load < 0:
        raise InvalidInputError('design and load must be finite, load >= 0')
    if x[0, 0] <= 0 or x[0, 1] < 0:
        raise InvalidInputError('k must be > 0 and c >= 0')
    if x[0, 2] <= space.fixed.l2:
        raise InvalidInputError(f'L must exceed l2 = {space.fixed.l2:g} m')
    model = TrueModel(space, cfg.objective, cfg.simulation())
    with np.errstate(all='ignore'):  # an overflow is reported below, as one line
        row = load_sweep(model, x[0], [float(load)])[0]
    true = {'d1': row.d1, 'f1': row.f1_decoupled, 'f2': row.f2_decoupled}
    true |= {'f1 coupled': row.f1_coupled, 'f2 coupled': row.f2_coupled}
    bad = [f'{name} = {value:g}' for name, value in true.items() if not math.isfinite(value)]
    if bad:
        msg = f'result not finite ({", ".join(bad)}): the inputs overflow double precision'
        raise InvalidInputError(msg)
    d1s = float(surrogate.predict(x)[0]) if surrogate is not None else float('nan')
    return {
        'd1_true': row.d1,
        'd1_surrogate': d1s,
        'f1_decoupled': row.f1_decoupled,
        'f2_decoupled': row.f2_decoupled,
        'f1_coupled': row.f1_coupled,
        'f2_coupled': row.f2_coupled,
        'k_kn_m': float(to_paper_units(x)[0, 0]),
    }
