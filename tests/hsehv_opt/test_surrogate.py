import numpy as np
import pytest

from hsehv_opt.errors import InvalidInputError, SurrogateError
from hsehv_opt.sampling import latin_hypercube
from hsehv_opt.surrogate import (
    GaussianRBF,
    Scaler,
    Surrogate,
    coefficients_in_basis,
    quadratic_features,
    r2_score,
    refine_surrogate,
)


def quad(x):
    k, c, L = x[:, 0] / 1e5, x[:, 1] / 1e3, x[:, 2]
    return 0.3 - 0.02 * k**2 + 0.01 * c**2 + 0.5 * (L - 6.5) ** 2 + 0.01 * k * c + 0.1 * k - 0.05 * c


def bumpy(x, space):
    u = space.to_unit(x)
    return quad(x) + 0.03 * np.sin(6 * u[:, 0]) * np.cos(5 * u[:, 1]) + 0.02 * u[:, 2] ** 3


def test_quadratic_is_recovered_exactly(space):
    x = latin_hypercube(space, 25, 1)
    s = Surrogate.fit(x, quad(x), lower=space.lower, upper=space.upper)
    xt = latin_hypercube(space, 50, 2)
    np.testing.assert_allclose(s.predict(xt), quad(xt), atol=1e-12)
    assert s.r2(xt, quad(xt)) == pytest.approx(1.0)
    # Scaled-basis coefficients convert exactly to the raw basis.
    si = s.rsm.coefficients_si()
    np.testing.assert_allclose(quadratic_features(xt) @ si, quad(xt), atol=1e-10)
    assert si[9] == pytest.approx(0.3 + 0.5 * 6.5**2, rel=1e-9)
    assert si[2] == pytest.approx(0.5, rel=1e-9)


def test_coefficient_conversion_on_random_beta(rng):
    scaler = Scaler.from_bounds([1.0, -2.0, 3.0], [5.0, 4.0, 3.5])
    beta = rng.normal(size=10)
    x = rng.uniform([1, -2, 3], [5, 4, 3.5], size=(20, 3))
    ref = quadratic_features(scaler.scale(x)) @ beta
    for b in (None, np.array([1e-3, 1.0, 2.0])):
        coef = coefficients_in_basis(beta, scaler, b)
        z = x if b is None else x * b
        np.testing.assert_allclose(quadratic_features(z) @ coef, ref, atol=1e-9)


def test_rbf_interpolates_and_improves_off_sample(space):
    x = latin_hypercube(space, 40, 5)
    y = bumpy(x, space)
    plain = Surrogate.fit(x, y, lower=space.lower, upper=space.upper)
    corr = plain.with_rbf(x, y)
    np.testing.assert_allclose(corr.predict(x), y, atol=1e-6)
    xt = latin_hypercube(space, 200, 6)
    assert corr.r2(xt, bumpy(xt, space)) > plain.r2(xt, bumpy(xt, space))
    assert corr.kind == 'rsm_rbf' and 0.03 <= corr.rbf.sigma <= 1.5
    assert corr.coefficients()['rbf_sigma_unit'] == corr.rbf.sigma


def test_rbf_fixed_sigma_and_errors(space):
    u = np.random.default_rng(0).random((12, 3))
    r = GaussianRBF.fit(u, np.sin(u[:, 0]), sigma=0.3)
    assert r.sigma == 0.3
    with pytest.raises(InvalidInputError):
        GaussianRBF.fit(u, u[:, 0], sigma=-1.0)


def test_r2_eq28():
    y = np.array([1.0, 2.0, 3.0, 4.0])
    assert r2_score(y, y) == 1.0
    assert r2_score(y, np.full(4, 2.5)) == 0.0
    assert r2_score(y, y + 1.0) == pytest.approx(1 - 4 / 5)
    assert np.isnan(r2_score(np.ones(3), np.ones(3)))


def test_fit_needs_ten_samples_and_finite_data(space):
    x = latin_hypercube(space, 9, 1)
    with pytest.raises(SurrogateError, match='at least 10'):
        Surrogate.fit(x, quad(x))
    x = latin_hypercube(space, 12, 1)
    y = quad(x)
    y[0] = np.nan
    with pytest.raises(InvalidInputError, match='non-finite'):
        Surrogate.fit(x, y)


def test_refine_loop_adds_rbf_then_samples(space):
    f = lambda x: bumpy(x, space)
    xtr, xte = latin_hypercube(space, 15, 1), latin_hypercube(space, 60, 2)
    calls = []

    def add(it):
        calls.append(it)
        xn = latin_hypercube(space, 15, 100 + it)
        return xn, f(xn)

    res = refine_surrogate(
        xtr,
        f(xtr),
        xte,
        f(xte),
        lower=space.lower,
        upper=space.upper,
        kind='auto',
        r2_threshold=0.999,
        max_iterations=3,
        add_samples=add,
    )
    kinds = [h.kind for h in res.history]
    assert kinds[:2] == ['rsm', 'rsm_rbf']
    assert calls == [1, 2, 3][: len(calls)] and len(calls) >= 1
    assert res.true_evaluations == 15 * len(calls)
    best = max(h.r2_test for h in res.history)
    assert res.surrogate.r2(xte, f(xte)) == pytest.approx(best)
    # Reached quickly when the threshold is lax; rsm never adds the correction.
    easy = refine_surrogate(
        xtr, f(xtr), xte, f(xte), lower=space.lower, upper=space.upper, kind='rsm', r2_threshold=0.5
    )
    assert easy.reached and [h.kind for h in easy.history] == ['rsm']
    with pytest.raises(InvalidInputError):
        refine_surrogate(xtr, f(xtr), xte, f(xte), lower=space.lower, upper=space.upper, kind='kriging')


def test_log_scaled_variables_fit_a_quadratic_in_ln_exactly():
    """d1 quadratic in (ln k, ln c, L) is reproduced exactly with log=(True, True, False), and the
    coefficients are those of that basis; the plain scaling cannot."""
    from hsehv_opt.surrogate import Surrogate

    rng = np.random.default_rng(3)
    lo, hi = np.array([5e4, 500.0, 6.2]), np.array([4e5, 2e4, 6.8])
    x = lo * (hi / lo) ** rng.random((40, 3))
    x[:, 2] = lo[2] + (hi[2] - lo[2]) * rng.random(40)
    z = np.column_stack([np.log(x[:, 0]), np.log(x[:, 1]), x[:, 2]])
    y = 0.1 + 0.02 * (z[:, 1] - 8.7) ** 2 + 0.01 * z[:, 0] - 0.003 * z[:, 2] * z[:, 1]
    sur = Surrogate.fit(x, y, lower=lo, upper=hi, log=(True, True, False))
    assert sur.r2(x, y) == pytest.approx(1.0, abs=1e-12)
    coef = dict(zip(sur.coefficients()['names'], sur.rsm.coefficients_si()))
    assert coef['ln(c)^2'] == pytest.approx(0.02, rel=1e-8)
    assert coef['ln(k)'] == pytest.approx(0.01, rel=1e-8)
    assert coef['ln(c)*L'] == pytest.approx(-0.003, rel=1e-8)
    assert np.all(np.isnan(sur.rsm.coefficients_paper()))
    plain = Surrogate.fit(x, y, lower=lo, upper=hi)
    assert plain.r2(x, y) < 0.99
