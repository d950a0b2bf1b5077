import numpy as np
import pytest

from hsehv_opt.problem import DesignProblem
from hsehv_opt.space import DesignSpace


def test_vectorised_evaluate_objectives_and_constraints(table2_surrogate, space):
    p = DesignProblem(space, table2_surrogate.predict)
    x = space.from_unit(np.random.default_rng(1).random((7, 3)))
    out = p.evaluate(x, return_as_dictionary=True)
    assert out['F'].shape == (7, 2) and out['G'].shape == (7, 2)
    np.testing.assert_allclose(out['F'][:, 0], table2_surrogate.predict(x))
    np.testing.assert_allclose(out['F'][:, 1], -np.sqrt(4 * x[:, 0] / 1535.0) / (2 * np.pi))
    assert np.all(out['G'] < 0)  # eq 23 bounds are feasible everywhere
    p3 = DesignProblem(space, table2_surrogate.predict, use_d3=True)
    F3 = p3.evaluate(x, return_as_dictionary=True)['F']
    l1 = x[:, 2] - 3.7
    np.testing.assert_allclose(F3[:, 2], -np.sqrt(2 * x[:, 0] * (l1**2 + 3.7**2) / 8090.0) / (2 * np.pi))


def test_penalty_and_scaling(table2_surrogate):
    sp = DesignSpace((5e4, 500, 6.4), (5e5, 5000, 6.7))
    plain = DesignProblem(sp, table2_surrogate.predict)
    pen = DesignProblem(sp, table2_surrogate.predict, penalty=100.0, objective_scale=[0.1, 2.0])
    assert pen.n_ieq_constr == 0 and plain.n_ieq_constr == 2
    x = np.array([[6e4, 1000.0, 6.5], [3e5, 1000.0, 6.5]])  # first infeasible at full load
    Fp = pen.evaluate(x, return_as_dictionary=True)['F']
    F = plain.objectives(x)
    G = plain.constraints(x)
    assert G[0, 0] > 0 and G[1, 0] < 0
    np.testing.assert_allclose(pen.unscale(Fp)[1], F[1])
    assert pen.unscale(Fp)[0, 0] == pytest.approx(F[0, 0] + 100.0 * G[0, 0])
