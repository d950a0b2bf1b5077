import numpy as np
import pytest

from hsehv_opt.algorithms import GASettings
from hsehv_opt.indicators import dense_reference_front, reference_point
from hsehv_opt.problem import DesignProblem
from hsehv_opt.studies.comparison import compare_algorithms


@pytest.mark.slow
def test_table5_rows(table2_surrogate, space):
    p = DesignProblem(space, table2_surrogate.predict)
    _, Fr = dense_reference_front(p.objectives, p.constraints, space, (201, 21, 11), densify_rounds=1)
    ref = reference_point(Fr)
    rows = compare_algorithms(
        p, Fr, ref, ['nsga2', 'moead'], [1, 2], GASettings(generations=25, population=20)
    )
    assert [r.algorithm for r in rows] == ['nsga2', 'moead']
    for r in rows:
        assert r.runs == 2 and r.evaluations == pytest.approx(25 * 20, rel=0.05)
        assert 0.9 < r.hv_ratio_mean <= 1.001
        assert r.gd_mean >= 0 and r.time_mean_s > 0 and np.isfinite(r.spacing_mean)
