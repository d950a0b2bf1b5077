"""Table 2 of the paper: the fit gives back eq 31 (kN/m basis) except its misprinted x2 term."""

import numpy as np
import pytest

from hsehv_opt.algorithms import GASettings, run_moga
from hsehv_opt.indicators import dense_reference_front
from hsehv_opt.objectives import d3_linear_fit, natural_frequencies
from hsehv_opt.problem import DesignProblem
from hsehv_opt.selection import select
from hsehv_opt.space import from_paper_units, to_paper_units
from hsehv_opt.studies.table2 import load_table2
from hsehv_opt.surrogate import quadratic_features
from hsehv_sim import paper

EQ31_PRINTED = np.array(paper.EQ31_PRINTED)
EQ31_MISPRINTED_INDEX = paper.EQ31_MISPRINTED_INDEX
EQ32_P1, EQ32_P2 = paper.EQ32_P1, paper.EQ32_P2
EQ37_DESIGN_PAPER_UNITS = paper.EQ37_DESIGN_PAPER_UNITS


def test_table2_csv_reader_round_trip(table2, tmp_path):
    path = tmp_path / 'table2.csv'
    rows = np.column_stack([table2.x_paper, table2.d1, table2.d2, table2.d3])
    body = ''.join(','.join(repr(float(v)) for v in r) + '\n' for r in rows)
    path.write_text('x1_kN_m,x2_N_s_m,x3_m,d1_m_s2,d2_Hz,d3_Hz\n' + body)
    again = load_table2(path)
    np.testing.assert_array_equal(again.x_paper, table2.x_paper)
    np.testing.assert_array_equal(again.d3, table2.d3)
    assert table2.x_paper.shape == (30, 3)
    assert table2.x_paper[6, 0] == 239.2 and table2.d3[6] == -5.92  # row 7 as printed (its d3 is a misprint)


def test_fit_returns_eq31_except_x2(table2_surrogate):
    coef = table2_surrogate.rsm.coefficients_paper()
    good = [i for i in range(10) if i != EQ31_MISPRINTED_INDEX]
    # The printed coefficients carry 5 significant digits; x3^2 (0.1149) only 4.
    np.testing.assert_allclose(coef[good], EQ31_PRINTED[good], rtol=2.5e-4)
    assert coef[EQ31_MISPRINTED_INDEX] == pytest.approx(-3.4745e-4, rel=1e-4)
    assert abs(coef[EQ31_MISPRINTED_INDEX] - EQ31_PRINTED[EQ31_MISPRINTED_INDEX]) > 2e-4


def test_si_and_paper_coefficients_describe_the_same_surface(table2_surrogate, table2, space):
    x = space.from_unit(np.random.default_rng(3).random((50, 3)))
    via_si = quadratic_features(x) @ table2_surrogate.rsm.coefficients_si()
    via_paper = quadratic_features(to_paper_units(x)) @ table2_surrogate.rsm.coefficients_paper()
    np.testing.assert_allclose(via_si, table2_surrogate.predict(x), rtol=1e-9)
    np.testing.assert_allclose(via_paper, table2_surrogate.predict(x), rtol=1e-9)


def test_printed_x2_term_makes_d1_negative_at_the_optimum(table2_surrogate):
    x = np.array([[200.0, 5000.0, 6.7]])
    printed = float((quadratic_features(x) @ EQ31_PRINTED)[0])
    assert printed < 0.0
    assert float(table2_surrogate.predict(from_paper_units(x))[0]) > 0.1


def test_d2_matches_eq17_and_eq32_refits(table2, space):
    f1, f2 = natural_frequencies(table2.x_si, space)
    np.testing.assert_array_equal(np.round(-f1, 2), table2.d2)
    # d3 as printed: 27 of 30 rows; rows 7, 15, 17 are off in the last digit(s).
    assert list(np.nonzero(np.round(-f2, 2) != table2.d3)[0] + 1) == [7, 15, 17]
    p1, p2, r2 = d3_linear_fit(table2.d2, table2.d3)
    assert p1 == pytest.approx(EQ32_P1, abs=5e-4)
    assert p2 == pytest.approx(EQ32_P2, abs=5e-4)
    assert 0.985 < r2 < 0.995


@pytest.fixture(scope='module')
def table2_front(table2_surrogate, space):
    problem = DesignProblem(space, table2_surrogate.predict)
    res = run_moga(problem, GASettings(generations=120, seed=3))
    return problem, res


def test_front_ends_and_optimum(table2_front, table2_surrogate, space):
    problem, res = table2_front
    X = to_paper_units(res.X)
    # Both ends sit at the largest damping and shoe distance; k spans the whole range.
    np.testing.assert_allclose(X[0], [200.0, 5000.0, 6.7], rtol=2e-3)
    np.testing.assert_allclose(X[-1], [500.0, 5000.0, 6.7], rtol=2e-3)
    # The dense reference front agrees.
    Xr, Fr = dense_reference_front(
        problem.objectives, problem.constraints, space, (201, 21, 11), densify_rounds=1
    )
    np.testing.assert_allclose(to_paper_units(Xr[0]), [200.0, 5000.0, 6.7])
    assert res.F[0, 0] == pytest.approx(Fr[0, 0], abs=1e-4)
    assert res.F[0, 0] == pytest.approx(0.1549, abs=5e-4)


def test_lambda_06_picks_min_d1_end_with_mu_04(table2_front):
    _, res = table2_front
    sel = select(res.F, 0.6)
    assert sel.index == int(np.argmin(res.F[:, 0]))
    assert sel.mu == pytest.approx(0.4)
    # A weight favouring frequency picks the other end.
    sel2 = select(res.F, 0.3)
    assert res.F[sel2.index, 1] == pytest.approx(res.F[:, 1].min(), abs=1e-3)
    assert sel2.mu == pytest.approx(0.3, abs=1e-4)


def test_paper_point_is_dominated(table2_surrogate):
    k, c, L = EQ37_DESIGN_PAPER_UNITS
    pts = from_paper_units(np.array([[k, c, L], [k, 5000.0, L]]))
    d1 = table2_surrogate.predict(pts)
    assert d1[1] < d1[0]  # same k (same d2), larger c: better d1
