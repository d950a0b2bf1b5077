"""Response-surface surrogate of d1: full quadratic RSM (eq 24/31) + Gaussian RBF residual (eq 25-27).

Modelling choices (stated):

* The RSM is fitted by ordinary least squares on variables scaled to [-1, 1] over a box (the design
  space, or the data range when none is given); its coefficients are converted exactly back to the SI
  basis and to the paper's basis (k in kN/m), in eq 31's term order.
* The RBF correction interpolates the RSM residual at the training points (eq 27) with a Gaussian
  basis (eq 26) on variables scaled to [0, 1]. Its width ``sigma`` (in those [0, 1] units) is either
  given or chosen by leave-one-out cross-validation (Rippa's closed form) over a log grid; a tiny
  nugget (1e-10) on the diagonal keeps the interpolation matrix invertible.
* R^2 is eq 28 on whatever set is passed (training or test).
* Optionally (``log`` per variable, e.g. for the ride model, whose d1 falls steeply at small
  damping) a variable enters through its natural logarithm: the scaling is then affine in ln x, and
  the coefficients are given in the basis (ln k, ln c, L) with names saying so.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from hsehv_opt.errors import InvalidInputError, SurrogateError
from hsehv_opt.space import PAPER_UNIT_SCALE, check_designs

#: Term names in eq 31's order (x1 = k, x2 = c, x3 = L).
TERM_NAMES: tuple[str, ...] = ('k^2', 'c^2', 'L^2', 'k*c', 'k*L', 'c*L', 'k', 'c', 'L', '1')
#: Same terms with the paper's x1, x2, x3 notation.
PAPER_TERM_NAMES: tuple[str, ...] = ('x1^2', 'x2^2', 'x3^2', 'x1*x2', 'x1*x3', 'x2*x3', 'x1', 'x2', 'x3', '1')
_PAIRS = ((0, 1), (0, 2), (1, 2))
RBF_NUGGET = 1e-10
SIGMA_GRID = np.geomspace(0.03, 1.5, 40)


def quadratic_features(s: np.ndarray) -> np.ndarray:
    """Full quadratic basis of (n, 3) points in eq 31's term order, shape (n, 10)."""
    s = np.asarray(s, float)
    cols = [s[:, i] ** 2 for i in range(3)]
    cols += [s[:, i] * s[:, j] for i, j in _PAIRS]
    cols += [s[:, i] for i in range(3)]
    cols.append(np.ones(len(s)))
    return np.column_stack(cols)


def r2_score(y: np.ndarray, y_hat: np.ndarray) -> float:
    """Coefficient of determination, eq 28 (NaN for fewer than 2 points or constant y)."""
    y, y_hat = np.asarray(y, float), np.asarray(y_hat, float)
    if y.size < 2:
        return float('nan')
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    if ss_tot == 0.0:
        return float('nan')
    return 1.0 - float(np.sum((y - y_hat) ** 2)) / ss_tot


@dataclass(frozen=True)
class Scaler:
    """Affine map of designs to [-1, 1]^3: s = (f(x) - centre) / half, f = ln for the ``log`` variables."""

    centre: np.ndarray
    half: np.ndarray
    log: tuple[bool, bool, bool] = (False, False, False)

    @classmethod
    def from_bounds(
        cls, lower: Sequence[float], upper: Sequence[float], log: Sequence[bool] | None = None
    ) -> Scaler:
        lo, hi = np.asarray(lower, float), np.asarray(upper, float)
        if np.any(hi <= lo):
            raise SurrogateError('scaling box has an empty or reversed side')
        flags = tuple(bool(v) for v in (log or (False, False, False)))
        if len(flags) != 3:
            raise SurrogateError('log needs one flag per variable (k, c, L)')
        if any(f and v <= 0.0 for f, v in zip(flags, lo)):
            raise SurrogateError('a variable scaled by its logarithm needs a lower bound > 0')
        sc = cls(np.zeros(3), np.ones(3), flags)
        flo, fhi = sc.basis(lo), sc.basis(hi)
        return cls(0.5 * (flo + fhi), 0.5 * (fhi - flo), flags)

    def basis(self, x: np.ndarray) -> np.ndarray:
        """x with the ``log`` variables replaced by their natural logarithm."""
        x = np.asarray(x, float)
        if not any(self.log):
            return x
        out = np.array(x, float, copy=True)
        for i, flag in enumerate(self.log):
            if flag:
                with np.errstate(divide='ignore', invalid='ignore'):
                    out[..., i] = np.log(out[..., i])
        return out

    def scale(self, x: np.ndarray) -> np.ndarray:
        return (self.basis(x) - self.centre) / self.half

    def unit(self, x: np.ndarray) -> np.ndarray:
        """Designs scaled to [0, 1]^3 (the RBF's space)."""
        return 0.5 * (self.scale(x) + 1.0)

    def term_names(self) -> tuple[str, ...]:
        """Names of the RSM terms in the coefficients' basis (ln k etc. for the log variables)."""
        names = [f'ln({v})' if f else v for v, f in zip(('k', 'c', 'L'), self.log)]
        sq = [f'{n}^2' for n in names]
        pairs = [f'{names[i]}*{names[j]}' for i, j in _PAIRS]
        return tuple(sq + pairs + names + ['1'])


def coefficients_in_basis(
    beta: np.ndarray, scaler: Scaler, basis_scale: np.ndarray | None = None
) -> np.ndarray:
    """Convert scaled-variable coefficients to the basis z = x * basis_scale (x in SI), exactly.

    With s = D (z - z0), f = b0 + g.s + s^T Q s becomes const + (D g - 2 A z0).z + z^T A z,
    A = D Q D.
    """
    b = np.ones(3) if basis_scale is None else np.asarray(basis_scale, float)
    z0 = scaler.centre * b
    d = 1.0 / (scaler.half * b)
    q = np.diag(beta[0:3]).astype(float)
    for (i, j), v in zip(_PAIRS, beta[3:6]):
        q[i, j] = q[j, i] = 0.5 * v
    g = beta[6:9]
    a = d[:, None] * q * d[None, :]
    lin = d * g - 2.0 * a @ z0
    const = beta[9] - float(g @ (d * z0)) + float(z0 @ a @ z0)
    out = np.empty(10)
    out[0:3] = np.diag(a)
    out[3:6] = [2.0 * a[i, j] for i, j in _PAIRS]
    out[6:9] = lin
    out[9] = const
    return out


@dataclass
class QuadraticRSM:
    """Full quadratic response surface fitted by least squares on scaled variables."""

    scaler: Scaler
    beta: np.ndarray  #: coefficients on the scaled variables, eq 31 order

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, scaler: Scaler) -> QuadraticRSM:
        x = check_designs(x)
        y = np.asarray(y, float).ravel()
        if len(y) != len(x):
            raise InvalidInputError(f'{len(x)} designs but {len(y)} responses')
        if not np.all(np.isfinite(y)):
            raise InvalidInputError('responses contain non-finite values')
        if len(x) < 10:
            raise SurrogateError(f'a full quadratic needs at least 10 samples, got {len(x)}')
        a = quadratic_features(scaler.scale(x))
        if np.linalg.matrix_rank(a) < 10:
            raise SurrogateError('samples do not determine the 10 quadratic coefficients')
        beta, *_ = np.linalg.lstsq(a, y, rcond=None)
        return cls(scaler, beta)

    def predict(self, x: np.ndarray) -> np.ndarray:
        return quadratic_features(self.scaler.scale(np.atleast_2d(x))) @ self.beta

    def coefficients_si(self) -> np.ndarray:
        """Coefficients for x in SI (k [N/m], c [N s/m], L [m]; ln of them for the log variables),
        eq 31 order (names: ``scaler.term_names()``)."""
        return coefficients_in_basis(self.beta, self.scaler)

    def coefficients_paper(self) -> np.ndarray:
        """Coefficients for the paper's basis (x1 = k in kN/m), eq 31 order (NaN with log variables)."""
        if any(self.scaler.log):
            return np.full(10, np.nan)
        return coefficients_in_basis(self.beta, self.scaler, PAPER_UNIT_SCALE)


def _gauss(d2: np.ndarray, sigma: float) -> np.ndarray:
    return np.exp(-d2 / (2.0 * sigma * sigma))


def _sqdist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances (n, m) by |a|^2 + |b|^2 - 2 a.b (clipped at 0)."""
    d2 = (a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :] - 2.0 * a @ b.T
    return np.maximum(d2, 0.0)


def loocv_sigma(u: np.ndarray, r: np.ndarray, grid: np.ndarray = SIGMA_GRID) -> float:
    """Gaussian width minimising the leave-one-out error of the interpolant (Rippa 1999)."""
    d2 = _sqdist(u, u)
    best, best_err = float(grid[0]), np.inf
    eye = np.eye(len(u))
    for sigma in grid:
        a = _gauss(d2, sigma) + RBF_NUGGET * eye
        try:
            inv = np.linalg.inv(a)
        except np.linalg.LinAlgError:
            continue
        if not np.all(np.isfinite(inv)) or np.linalg.cond(a) > 1e12:
            continue
        err = float(np.sum((inv @ r / np.diag(inv)) ** 2))
        if err < best_err:
            best, best_err = float(sigma), err
    return best


@dataclass
class GaussianRBF:
    """Gaussian RBF interpolant (eq 25-27) on [0, 1]-scaled variables."""

    centres: np.ndarray
    weights: np.ndarray
    sigma: float

    @classmethod
    def fit(cls, u: np.ndarray, r: np.ndarray, sigma: float | str = 'loocv') -> GaussianRBF:
        u = np.asarray(u, float)
        r = np.asarray(r, float)
        if sigma == 'loocv':
            s = loocv_sigma(u, r)
        else:
            s = float(sigma)
            if not np.isfinite(s) or s <= 0.0:
                raise InvalidInputError(f"RBF sigma must be > 0 or 'loocv', got {sigma!r}")
        a = _gauss(_sqdist(u, u), s) + RBF_NUGGET * np.eye(len(u))
        try:
            w = np.linalg.solve(a, r)
        except np.linalg.LinAlgError as exc:
            raise SurrogateError(f'RBF system is singular for sigma = {s:g}') from exc
        return cls(u, w, s)

    def predict(self, u: np.ndarray) -> np.ndarray:
        return _gauss(_sqdist(np.atleast_2d(u), self.centres), self.sigma) @ self.weights


@dataclass
class Surrogate:
    """RSM with an optional RBF residual correction; vectorised ``predict`` over (n, 3) SI designs."""

    rsm: QuadraticRSM
    rbf: GaussianRBF | None = None

    @classmethod
    def fit(
        cls,
        x: np.ndarray,
        y: np.ndarray,
        *,
        lower: Sequence[float] | None = None,
        upper: Sequence[float] | None = None,
        rbf: bool = False,
        sigma: float | str = 'loocv',
        log: Sequence[bool] | None = None,
    ) -> Surrogate:
        """Fit to designs ``x`` (SI) and responses ``y``; scale over [lower, upper] or the data range
        (``log``: variables that enter through their logarithm)."""
        x = check_designs(x)
        if lower is None or upper is None:
            lower, upper = x.min(axis=0), x.max(axis=0)
        scaler = Scaler.from_bounds(lower, upper, log)
        rsm = QuadraticRSM.fit(x, y, scaler)
        sur = cls(rsm)
        if rbf:
            sur = sur.with_rbf(x, y, sigma)
        return sur

    def with_rbf(self, x: np.ndarray, y: np.ndarray, sigma: float | str = 'loocv') -> Surrogate:
        """Copy with the RBF correction of the RSM residual at (x, y)."""
        resid = np.asarray(y, float) - self.rsm.predict(x)
        return Surrogate(self.rsm, GaussianRBF.fit(self.rsm.scaler.unit(x), resid, sigma))

    @property
    def kind(self) -> str:
        return 'rsm' if self.rbf is None else 'rsm_rbf'

    def predict(self, x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, float))
        y = self.rsm.predict(x)
        if self.rbf is not None:
            y = y + self.rbf.predict(self.rsm.scaler.unit(x))
        return y

    def r2(self, x: np.ndarray, y: np.ndarray) -> float:
        if len(x) == 0:
            return float('nan')
        return r2_score(y, self.predict(x))

    def coefficients(self) -> dict[str, object]:
        """RSM coefficients in SI and paper units, with the RBF width if corrected."""
        return {
            'names': list(self.rsm.scaler.term_names()),
            'si': self.rsm.coefficients_si().tolist(),
            'paper_names': list(PAPER_TERM_NAMES),
            'paper_kn_m': self.rsm.coefficients_paper().tolist(),
            'rbf_sigma_unit': None if self.rbf is None else self.rbf.sigma,
            'rbf_centres': 0 if self.rbf is None else len(self.rbf.centres),
        }


@dataclass
class RefineStep:
    """One pass of the refine loop."""

    iteration: int
    n_train: int
    kind: str
    r2_train: float
    r2_test: float


@dataclass
class RefineResult:
    """Outcome of :func:`refine_surrogate`."""

    surrogate: Surrogate
    x_train: np.ndarray
    y_train: np.ndarray
    history: list[RefineStep] = field(default_factory=list)
    reached: bool = False
    true_evaluations: int = 0


SURROGATE_KINDS = ('rsm', 'rsm_rbf', 'auto')


def refine_surrogate(
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_test: np.ndarray,
    y_test: np.ndarray,
    *,
    lower: Sequence[float],
    upper: Sequence[float],
    kind: str = 'auto',
    r2_threshold: float = 0.99,
    max_iterations: int = 3,
    add_samples: Callable[[int], tuple[np.ndarray, np.ndarray]] | None = None,
    sigma: float | str = 'loocv',
    log: Sequence[bool] | None = None,
) -> RefineResult:
    """The paper's Steps 3-7: fit, test R^2, add the RBF correction (``auto``) or samples until
    the test R^2 reaches ``r2_threshold`` or ``max_iterations`` sample additions were made.

    ``add_samples(iteration)`` returns new evaluated training designs (x, y); without it only the
    RBF step is available. ``rsm`` never adds the correction, ``rsm_rbf`` always does. The
    surrogate returned is the pass with the best test R^2, with the training data it was fitted to.
    """
    if kind not in SURROGATE_KINDS:
        raise InvalidInputError(f'unknown surrogate {kind!r}; choose one of {SURROGATE_KINDS}')
    x_tr, y_tr = check_designs(x_train), np.asarray(y_train, float).ravel()
    use_rbf = kind == 'rsm_rbf'
    history: list[RefineStep] = []
    best: tuple[float, Surrogate, int] | None = None
    true_evals = 0
    it = 0
    while True:
        sur = Surrogate.fit(x_tr, y_tr, lower=lower, upper=upper, rbf=use_rbf, sigma=sigma, log=log)
        r2t = sur.r2(x_test, y_test)
        history.append(RefineStep(it, len(x_tr), sur.kind, sur.r2(x_tr, y_tr), r2t))
        if best is None or (np.isfinite(r2t) and r2t > best[0]):
            best = (r2t, sur, len(x_tr))
        reached = bool(np.isfinite(r2t) and r2t >= r2_threshold)
        if reached or not np.isfinite(r2t):
            break
        if kind == 'auto' and not use_rbf:
            use_rbf = True
            continue
        if add_samples is None or it >= max_iterations:
            break
        it += 1
        x_new, y_new = add_samples(it)
        true_evals += len(x_new)
        x_tr = np.vstack([x_tr, check_designs(x_new)])
        y_tr = np.concatenate([y_tr, np.asarray(y_new, float).ravel()])
    # Keep the pass with the best test R^2: more samples do not always raise it.
    n = best[2]
    return RefineResult(best[1], x_tr[:n], y_tr[:n], history, reached, true_evals)
