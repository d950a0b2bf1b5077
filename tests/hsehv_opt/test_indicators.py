import numpy as np
import pytest
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from hsehv_opt.indicators import (
    dense_reference_front,
    generational_distance,
    generational_distance_pymoo,
    hypervolume,
    nondominated,
    nondominated_2d,
    reference_point,
    spacing,
)


def test_nondominated_2d_agrees_with_pymoo_and_brute_force(rng):
    F = rng.random((400, 2))
    a = set(nondominated_2d(F).tolist())
    assert a == set(nondominated(F).tolist())
    assert a == set(NonDominatedSorting().do(F, only_non_dominated_front=True).tolist())
    for i in range(len(F)):
        dominated = np.any(np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1))
        assert (i in a) != dominated


def test_hypervolume_of_a_staircase():
    F = np.array([[0.0, 1.0], [1.0, 0.0]])
    assert hypervolume(F, np.array([2.0, 2.0])) == pytest.approx(3.0)
    assert hypervolume(np.array([[3.0, 3.0]]), np.array([2.0, 2.0])) == 0.0
    np.testing.assert_allclose(reference_point(F), [1.1, 1.1])


def test_gd_and_spacing():
    ref = np.column_stack([np.linspace(0, 1, 101), 1 - np.linspace(0, 1, 101)])
    assert generational_distance(ref[::10], ref) == 0.0
    shifted = ref[::10] + [0.0, 0.1]
    assert generational_distance(shifted, ref) == pytest.approx(
        generational_distance_pymoo(shifted, ref), rel=0.3
    )
    assert generational_distance(shifted, ref) > 0.05
    assert spacing(ref[::10]) == pytest.approx(0.0, abs=1e-12)
    assert spacing(np.array([[0, 1], [0.1, 0.9], [1, 0]])) > 0.1


def test_dense_reference_front_of_analytic_problem(space):
    # min (u_k + 0.1 u_c^2, -u_k) : front is u_c = 0, any u_k; HV known in closed form.
    def obj(x):
        u = space.to_unit(x)
        return np.column_stack([u[:, 0] + 0.1 * u[:, 1] ** 2, -u[:, 0]])

    def con(x):
        return np.zeros((len(x), 2))

    X, F = dense_reference_front(obj, con, space, (51, 11, 3))
    np.testing.assert_allclose(space.to_unit(X)[:, 1], 0.0)
    ref = np.array([1.0, 0.0])
    assert hypervolume(F, ref) == pytest.approx(0.5, rel=2e-3)
    assert len(F) > 51  # densified beyond the grid
